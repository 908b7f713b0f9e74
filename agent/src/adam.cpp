#include "navsafe/agent/adam.h"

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
  // θ −= lr/c1 · m / (sqrt(v/c2) + eps)
  const float step = static_cast<float>(lr / c1);
  const float inv_c2 = static_cast<float>(1.0 / c2);
  const float eps = static_cast<float>(eps_);
  float* m = m_.data();
  float* v = v_.data();
  const size_t n = m_.size();
  for (size_t j = 0; j < n; ++j) {
    const float g = grads[j];
    m[j] = b1 * m[j] + (1.0f - b1) * g;
    v[j] = b2 * v[j] + (1.0f - b2) * g * g;
    params[j] -= step * m[j] / (std::sqrt(v[j] * inv_c2) + eps);
  }
}

double ClipGradNorm(float* grads, size_t n, double max_norm) {
  double s = 0.0;
  for (size_t j = 0; j < n; ++j) s += double(grads[j]) * double(grads[j]);
  const double norm = std::sqrt(s);
  if (max_norm > 0.0 && norm > max_norm) {
    const float k = static_cast<float>(max_norm / (norm + 1e-6));
    for (size_t j = 0; j < n; ++j) grads[j] *= k;
  }
  return norm;
}

}  // namespace agent
}  // namespace navsafe
