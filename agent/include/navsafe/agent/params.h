// ParamSet: every trainable tensor of a network in one flat, contiguous
// value vector with a matching gradient vector, so that Adam, the global
// gradient-norm clip and checkpoints work on one array. Tensors are
// column-major (Eigen's default). Not thread-safe for writes; concurrent
// const reads (inference from several threads) are fine.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace navsafe {
namespace agent {

template <typename T>
using MatX = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
template <typename T>
using VecX = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using RowX = Eigen::Matrix<T, 1, Eigen::Dynamic>;

template <typename T>
class ParamSet {
 public:
  struct Entry {
    std::string name;
    int rows = 0;
    int cols = 0;
    size_t offset = 0;  // into values()/grads()
  };

  // Registers a rows × cols tensor; returns its handle (index). Must be
  // called before Finalize().
  int Add(const std::string& name, int rows, int cols);
  // Allocates values (zero) and grads (zero). Call once, after every Add.
  void Finalize();
  bool finalized() const { return finalized_; }

  size_t size() const { return values_.size(); }
  const std::vector<Entry>& entries() const { return entries_; }
  const Entry& entry(int h) const { return entries_[h]; }

  T* value(int h) { return values_.data() + entries_[h].offset; }
  const T* value(int h) const { return values_.data() + entries_[h].offset; }
  T* grad(int h) { return grads_.data() + entries_[h].offset; }
  const T* grad(int h) const { return grads_.data() + entries_[h].offset; }

  Eigen::Map<MatX<T>> ValueMat(int h) {
    return Eigen::Map<MatX<T>>(value(h), entries_[h].rows, entries_[h].cols);
  }
  Eigen::Map<const MatX<T>> ValueMat(int h) const {
    return Eigen::Map<const MatX<T>>(value(h), entries_[h].rows, entries_[h].cols);
  }
  Eigen::Map<MatX<T>> GradMat(int h) {
    return Eigen::Map<MatX<T>>(grad(h), entries_[h].rows, entries_[h].cols);
  }

  std::vector<T>& values() { return values_; }
  const std::vector<T>& values() const { return values_; }
  std::vector<T>& grads() { return grads_; }
  const std::vector<T>& grads() const { return grads_; }

  void ZeroGrad();
  // sqrt(Σ grad²), accumulated in double.
  double GradNorm() const;
  // Scales every gradient by s.
  void ScaleGrad(T s);

 private:
  std::vector<Entry> entries_;
  std::vector<T> values_;
  std::vector<T> grads_;
  size_t total_ = 0;
  bool finalized_ = false;
};

}  // namespace agent
}  // namespace navsafe
