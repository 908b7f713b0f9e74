#include "navsafe/agent/layers.h"

#include <algorithm>

namespace navsafe {
namespace agent {

// ---------------------------------------------------------------- Linear

template <typename T>
void Linear<T>::Register(ParamSet<T>* ps, const std::string& name, int in, int out) {
  in_ = in;
  out_ = out;
  w_ = ps->Add(name + ".w", out, in);
  b_ = ps->Add(name + ".b", out, 1);
}

template <typename T>
void Linear<T>::Forward(const ParamSet<T>& ps, const ConstRef<T>& x, MatX<T>* y) const {
  const auto W = ps.ValueMat(w_);
  const Eigen::Map<const VecX<T>> b(ps.value(b_), out_);
  y->resize(out_, x.cols());
  // Bias first, then accumulate the GEMM (Eigen's plain `=` would zero the
  // destination in an extra pass).
  y->colwise() = b;
  y->noalias() += W * x;
}

template <typename T>
void Linear<T>::Backward(ParamSet<T>* ps, const ConstRef<T>& x, const ConstRef<T>& dy,
                         MatX<T>* dx) const {
  auto gW = ps->GradMat(w_);
  gW.noalias() += dy * x.transpose();
  Eigen::Map<VecX<T>> gb(ps->grad(b_), out_);
  gb += dy.rowwise().sum();
  if (dx != nullptr) {
    const auto W = static_cast<const ParamSet<T>&>(*ps).ValueMat(w_);
    dx->resize(in_, dy.cols());
    dx->noalias() = W.transpose() * dy;
  }
}

// ----------------------------------------------------------- activations

template <typename T>
void ReluForward(MatX<T>* x) {
  *x = x->cwiseMax(T(0));
}

template <typename T>
void ReluBackward(const MatX<T>& y, MatX<T>* dy) {
  dy->array() = (y.array() > T(0)).select(dy->array(), T(0));
}

template <typename T>
void TanhForward(MatX<T>* x) {
  x->array() = x->array().tanh();
}

template <typename T>
void TanhBackward(const MatX<T>& y, MatX<T>* dy) {
  dy->array() *= T(1) - y.array().square();
}

// ------------------------------------------------------------------ LSTM

namespace {

// σ(z) = ½ tanh(z/2) + ½ (an identity): Eigen vectorises tanh for float.
template <typename Block>
void SigmoidInPlace(Block&& z) {
  using S = typename std::decay_t<Block>::Scalar;
  z.array() = (z.array() * S(0.5)).tanh() * S(0.5) + S(0.5);
}

}  // namespace

template <typename T>
void Lstm<T>::Register(ParamSet<T>* ps, const std::string& name, int in_step, int in_ctx,
                       int hidden) {
  in_step_ = in_step;
  in_ctx_ = in_ctx;
  hidden_ = hidden;
  wx_ = ps->Add(name + ".wx", 4 * hidden, in_step);
  wc_ = ps->Add(name + ".wc", 4 * hidden, in_ctx);
  wh_ = ps->Add(name + ".wh", 4 * hidden, hidden);
  b_ = ps->Add(name + ".b", 4 * hidden, 1);
}

template <typename T>
void Lstm<T>::Forward(const ParamSet<T>& ps, const ConstRef<T>& steps, const ConstRef<T>& ctx,
                      const ConstRef<T>& mask, int K, int B, Cache* cache) const {
  const int H = hidden_;
  Cache& C = *cache;
  C.K = K;
  C.B = B;
  const auto Wx = ps.ValueMat(wx_);
  const auto Wc = ps.ValueMat(wc_);
  const auto Wh = ps.ValueMat(wh_);
  const Eigen::Map<const VecX<T>> bias(ps.value(b_), 4 * H);

  C.zctx.resize(4 * H, B);
  C.zctx.colwise() = bias;
  C.zctx.noalias() += Wc * ctx;
  C.h.resize(H, (K + 1) * B);
  C.c.resize(H, (K + 1) * B);
  C.h.leftCols(B).setZero();
  C.c.leftCols(B).setZero();
  if (K == 0) return;
  C.gates.resize(4 * H, K * B);
  C.tanh_c.resize(H, K * B);
  C.mask = mask;
  // Context + bias in every step's block, then the input projections of
  // every step in one GEMM.
  for (int k = 0; k < K; ++k) C.gates.middleCols(k * B, B) = C.zctx;
  if (K * B <= 32) {
    // Tiny batches (inference): a coefficient-based product avoids the GEMM
    // packing overhead.
    C.gates.noalias() += Wx.lazyProduct(steps);
  } else {
    C.gates.noalias() += Wx * steps;
  }
  for (int k = 0; k < K; ++k) {
    auto z = C.gates.middleCols(k * B, B);
    if (k > 0) z.noalias() += Wh * C.h.middleCols(k * B, B);  // h = 0 before step 0
    SigmoidInPlace(z.topRows(2 * H));
    z.middleRows(2 * H, H).array() = z.middleRows(2 * H, H).array().tanh();
    SigmoidInPlace(z.bottomRows(H));
    const auto cp = C.c.middleCols(k * B, B);
    auto cn = C.c.middleCols((k + 1) * B, B);
    auto tc = C.tanh_c.middleCols(k * B, B);
    auto hn = C.h.middleCols((k + 1) * B, B);
    cn.array() = z.middleRows(H, H).array() * cp.array() +
                 z.topRows(H).array() * z.middleRows(2 * H, H).array();
    tc.array() = cn.array().tanh();
    hn.array() = z.bottomRows(H).array() * tc.array();
    // Skipped steps pass the state through (overwrite, so nothing computed
    // for a padded slot can leak in).
    for (int b = 0; b < B; ++b) {
      if (!(C.mask(k, b) > T(0.5))) {
        cn.col(b) = C.c.col(k * B + b);
        hn.col(b) = C.h.col(k * B + b);
      }
    }
  }
}

template <typename T>
void Lstm<T>::Backward(ParamSet<T>* ps, const ConstRef<T>& steps, const ConstRef<T>& ctx,
                       const ConstRef<T>& dh_final, Cache* cache, MatX<T>* d_steps,
                       MatX<T>* d_ctx) const {
  const int H = hidden_;
  Cache& C = *cache;
  const int K = C.K, B = C.B;
  const ParamSet<T>& cps = *ps;
  const auto Wx = cps.ValueMat(wx_);
  const auto Wc = cps.ValueMat(wc_);
  const auto Wh = cps.ValueMat(wh_);
  if (K == 0) {
    // h_final = 0 regardless of the parameters.
    if (d_steps != nullptr) d_steps->setZero(in_step_, 0);
    if (d_ctx != nullptr) d_ctx->setZero(in_ctx_, B);
    return;
  }
  C.dh = dh_final;
  C.dc.setZero(H, B);
  C.dz.resize(4 * H, K * B);
  C.dh_prev.resize(H, B);
  const size_t H4 = size_t(4) * H;
  for (int k = K - 1; k >= 0; --k) {
    // One fused pass per sample (the compiler vectorises over j):
    //   dc̃ = dc + dh·o·(1 − tanh²c̃)
    //   dz_i = dc̃·g·i(1−i), dz_f = dc̃·c_prev·f(1−f), dz_g = dc̃·i·(1−g²),
    //   dz_o = dh·tanh c̃·o(1−o), dc_prev = dc̃·f.
    // A skipped step passes dh and dc through and has dz = 0.
    for (int b = 0; b < B; ++b) {
      const size_t col = size_t(k) * B + b;
      T* __restrict dz = C.dz.data() + col * H4;
      if (!(C.mask(k, b) > T(0.5))) {
        std::fill(dz, dz + H4, T(0));
        continue;
      }
      const T* __restrict G = C.gates.data() + col * H4;
      const T* __restrict tc = C.tanh_c.data() + col * H;
      const T* __restrict cp = C.c.data() + col * H;
      const T* __restrict dh = C.dh.data() + size_t(b) * H;
      T* __restrict dc = C.dc.data() + size_t(b) * H;
      for (int j = 0; j < H; ++j) {
        const T ig = G[j], fg = G[H + j], gg = G[2 * H + j], og = G[3 * H + j], t = tc[j];
        const T dct = dc[j] + dh[j] * og * (T(1) - t * t);
        dz[j] = dct * gg * ig * (T(1) - ig);
        dz[H + j] = dct * cp[j] * fg * (T(1) - fg);
        dz[2 * H + j] = dct * ig * (T(1) - gg * gg);
        dz[3 * H + j] = dh[j] * t * og * (T(1) - og);
        dc[j] = dct * fg;
      }
    }
    if (k == 0) break;  // nothing before step 0 needs dh
    C.dh_prev.noalias() = Wh.transpose() * C.dz.middleCols(k * B, B);
    for (int b = 0; b < B; ++b) {
      if (!(C.mask(k, b) > T(0.5))) C.dh_prev.col(b) = C.dh.col(b);
    }
    C.dh.swap(C.dh_prev);
  }
  // h before step 0 is zero: step 0 adds nothing to dWh.
  if (K > 1) {
    ps->GradMat(wh_).noalias() +=
        C.dz.rightCols((K - 1) * B) * C.h.middleCols(B, (K - 1) * B).transpose();
  }
  ps->GradMat(wx_).noalias() += C.dz * steps.transpose();
  C.dzsum = C.dz.leftCols(B);
  for (int k = 1; k < K; ++k) C.dzsum += C.dz.middleCols(k * B, B);
  ps->GradMat(wc_).noalias() += C.dzsum * ctx.transpose();
  Eigen::Map<VecX<T>>(ps->grad(b_), 4 * H) += C.dzsum.rowwise().sum();
  if (d_steps != nullptr) {
    d_steps->resize(in_step_, K * B);
    d_steps->noalias() = Wx.transpose() * C.dz;
  }
  if (d_ctx != nullptr) {
    d_ctx->resize(in_ctx_, B);
    d_ctx->noalias() = Wc.transpose() * C.dzsum;
  }
}

#define NAVSAFE_INSTANTIATE(T)                             \
  template class Linear<T>;                                \
  template class Lstm<T>;                                  \
  template void ReluForward<T>(MatX<T>*);                  \
  template void ReluBackward<T>(const MatX<T>&, MatX<T>*); \
  template void TanhForward<T>(MatX<T>*);                  \
  template void TanhBackward<T>(const MatX<T>&, MatX<T>*);
NAVSAFE_INSTANTIATE(float)
NAVSAFE_INSTANTIATE(double)
#undef NAVSAFE_INSTANTIATE

}  // namespace agent
}  // namespace navsafe
