#include "navsafe/agent/adam.h"

#include <Eigen/Core>
#include <cmath>

namespace navsafe {
namespace agent {

void Adam::Init(size_t n, double beta1, double beta2, double eps) {
  m_.assign(n, 0.0f);
  v_.assign(n, 0.0f);
  b1_ = beta1;
  b2_ = beta2;
  eps_ = eps;
  t_ = 0;
}

void Adam::Step(float* params, const float* grads, double lr) {
  ++t_;
  const float b1 = static_cast<float>(b1_), b2 = static_cast<float>(b2_);
  const double c1 = 1.0 - std::pow(b1_, double(t_));
  const double c2 = 1.0 - std::pow(b2_, double(t_));
  // θ −= lr/c1 · m / (sqrt(v/c2) + eps), vectorised by Eigen.
  const float step = static_cast<float>(lr / c1);
  const float inv_c2 = static_cast<float>(1.0 / c2);
  const float eps = static_cast<float>(eps_);
  const Eigen::Index n = static_cast<Eigen::Index>(m_.size());
  Eigen::Map<Eigen::ArrayXf> m(m_.data(), n), v(v_.data(), n), p(params, n);
  const Eigen::Map<const Eigen::ArrayXf> g(grads, n);
  m = b1 * m + (1.0f - b1) * g;
  v = b2 * v + (1.0f - b2) * g.square();
  p -= step * m / ((v * inv_c2).sqrt() + eps);
}

double ClipGradNorm(float* grads, size_t n, double max_norm) {
  Eigen::Map<Eigen::ArrayXf> g(grads, static_cast<Eigen::Index>(n));
  // Float sum of squares in Eigen's vectorised (pairwise-blocked) reduction;
  // ample precision for a clip threshold.
  const double norm = std::sqrt(double(g.square().sum()));
  if (max_norm > 0.0 && norm > max_norm) g *= static_cast<float>(max_norm / (norm + 1e-6));
  return norm;
}

}  // namespace agent
}  // namespace navsafe
