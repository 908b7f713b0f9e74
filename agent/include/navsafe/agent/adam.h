// Adam (Kingma & Ba 2015) with bias correction, over a flat parameter
// vector (ParamSet::values()). Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace navsafe {
namespace agent {

class Adam {
 public:
  void Init(size_t n, double beta1, double beta2, double eps);
  // θ ← θ − lr · m̂ / (sqrt(v̂) + eps) for every element.
  void Step(float* params, const float* grads, double lr);

  size_t size() const { return m_.size(); }
  int64_t step() const { return t_; }
  std::vector<float>& m() { return m_; }
  std::vector<float>& v() { return v_; }
  const std::vector<float>& m() const { return m_; }
  const std::vector<float>& v() const { return v_; }
  void set_step(int64_t t) { t_ = t; }

 private:
  std::vector<float> m_, v_;
  double b1_ = 0.9, b2_ = 0.999, eps_ = 1e-8;
  int64_t t_ = 0;
};

// Scales grads so that their global L2 norm is at most max_norm (0 = off).
// Returns the norm before clipping.
double ClipGradNorm(float* grads, size_t n, double max_norm);

}  // namespace agent
}  // namespace navsafe
