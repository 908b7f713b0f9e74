// Layers of the policy network with forward and hand-written backward.
//
// Convention: activations are column-major matrices [features × batch]
// (one column per sample), so every layer is one GEMM on contiguous memory.
// Backward() ACCUMULATES parameter gradients into the ParamSet (call
// ParamSet::ZeroGrad() first) and writes the input gradient when asked.
// Layers hold only handles into a ParamSet; the caller owns all buffers, so
// a forward pass allocates nothing once its buffers have their size.
// Templated on the scalar: float for training, double for gradient checks.
// Thread-safety: Forward() only reads parameters (safe concurrently with
// distinct output buffers); Backward() writes gradients (one caller).
#pragma once

#include <Eigen/Core>

#include "navsafe/agent/params.h"

namespace navsafe {
namespace agent {

template <typename T>
using ConstRef = Eigen::Ref<const MatX<T>>;

// y = W x + b, W [out × in].
template <typename T>
class Linear {
 public:
  Linear() = default;
  void Register(ParamSet<T>* ps, const std::string& name, int in, int out);

  int in() const { return in_; }
  int out() const { return out_; }
  int weight_handle() const { return w_; }
  int bias_handle() const { return b_; }

  // y [out × B] = W x + b; x [in × B].
  void Forward(const ParamSet<T>& ps, const ConstRef<T>& x, MatX<T>* y) const;
  // dW += dy xᵀ, db += Σ_cols dy; dx = Wᵀ dy when dx != nullptr.
  void Backward(ParamSet<T>* ps, const ConstRef<T>& x, const ConstRef<T>& dy, MatX<T>* dx) const;

 private:
  int in_ = 0, out_ = 0;
  int w_ = -1, b_ = -1;
};

// Activations, in place on the pre-activation; backward uses the OUTPUT y.
template <typename T>
void ReluForward(MatX<T>* x);
// dy ← dy ⊙ [y > 0].
template <typename T>
void ReluBackward(const MatX<T>& y, MatX<T>* dy);
template <typename T>
void TanhForward(MatX<T>* x);
// dy ← dy ⊙ (1 − y²).
template <typename T>
void TanhBackward(const MatX<T>& y, MatX<T>* dy);

// LSTM over a variable number of steps per sample, with a per-step context
// input shared by all steps (the robot features) and a 0/1 mask per step and
// sample. Step k of sample b is skipped when mask(k, b) = 0: its (h, c) pass
// through unchanged and the step contributes nothing to any gradient. With
// (h, c) starting at 0, a sample whose valid steps are a suffix of 0..K−1
// gets exactly the final state of an LSTM run over its valid steps only, and
// a sample with no valid step gets h = 0.
//
// Gates i, f, g, o (rows [0,H), [H,2H), [2H,3H), [3H,4H)):
//   z = Wx·x_k + Wc·ctx + Wh·h + b;  c̃ = σ(f)c + σ(i)tanh(g);  h̃ = σ(o)tanh(c̃).
template <typename T>
class Lstm {
 public:
  // Everything Forward() keeps for Backward(). Sized on first use for (K, B).
  struct Cache {
    int K = 0, B = 0;
    MatX<T> zctx;    // [4H × B]     Wc·ctx + b
    MatX<T> gates;   // [4H × K·B]   step k in columns [kB, (k+1)B): activated gates
    MatX<T> h;       // [H × (K+1)·B] block 0 = initial zeros, block k+1 = after step k
    MatX<T> c;       // [H × (K+1)·B]
    MatX<T> tanh_c;  // [H × K·B]    tanh(c̃_k)
    MatX<T> mask;    // [K × B]
    // Backward scratch.
    MatX<T> dz;               // [4H × K·B]
    MatX<T> dh, dc, dh_prev;  // [H × B]
    MatX<T> dzsum;            // [4H × B]
  };

  void Register(ParamSet<T>* ps, const std::string& name, int in_step, int in_ctx, int hidden);
  int hidden() const { return hidden_; }
  int in_step() const { return in_step_; }
  int in_ctx() const { return in_ctx_; }

  // steps [in_step × K·B] (step k's inputs in columns [kB, (k+1)B)),
  // ctx [in_ctx × B], mask [K × B] of 0/1. K may be 0. The final hidden
  // state is cache->h.rightCols(B) (see FinalH()).
  void Forward(const ParamSet<T>& ps, const ConstRef<T>& steps, const ConstRef<T>& ctx,
               const ConstRef<T>& mask, int K, int B, Cache* cache) const;
  static auto FinalH(const Cache& c) { return c.h.rightCols(c.B); }
  // dh_final [H × B]. Accumulates every parameter gradient; writes d_steps
  // [in_step × K·B] and d_ctx [in_ctx × B] when non-null.
  void Backward(ParamSet<T>* ps, const ConstRef<T>& steps, const ConstRef<T>& ctx,
                const ConstRef<T>& dh_final, Cache* cache, MatX<T>* d_steps, MatX<T>* d_ctx) const;

 private:
  int in_step_ = 0, in_ctx_ = 0, hidden_ = 0;
  int wx_ = -1, wc_ = -1, wh_ = -1, b_ = -1;
};

}  // namespace agent
}  // namespace navsafe
