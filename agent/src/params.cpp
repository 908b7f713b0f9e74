#include "navsafe/agent/params.h"

#include <cassert>
#include <cmath>

namespace navsafe {
namespace agent {

template <typename T>
int ParamSet<T>::Add(const std::string& name, int rows, int cols) {
  assert(!finalized_);
  Entry e;
  e.name = name;
  e.rows = rows;
  e.cols = cols;
  // Each tensor starts on a 16-float boundary so that column blocks of
  // small tensors stay aligned for SIMD loads (the padding is never read).
  e.offset = (total_ + 15) & ~size_t(15);
  total_ = e.offset + size_t(rows) * size_t(cols);
  entries_.push_back(e);
  return static_cast<int>(entries_.size()) - 1;
}

template <typename T>
void ParamSet<T>::Finalize() {
  values_.assign(total_, T(0));
  grads_.assign(total_, T(0));
  finalized_ = true;
}

template <typename T>
void ParamSet<T>::ZeroGrad() {
  std::fill(grads_.begin(), grads_.end(), T(0));
}

template <typename T>
double ParamSet<T>::GradNorm() const {
  double s = 0.0;
  for (const T g : grads_) s += double(g) * double(g);
  return std::sqrt(s);
}

template <typename T>
void ParamSet<T>::ScaleGrad(T s) {
  for (T& g : grads_) g *= s;
}

template class ParamSet<float>;
template class ParamSet<double>;

}  // namespace agent
}  // namespace navsafe
