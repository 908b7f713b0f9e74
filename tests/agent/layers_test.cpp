// Gradient checks of every layer against central finite differences, in
// double precision, plus the LSTM's masking contract.
#include "navsafe/agent/layers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "navsafe/common/rng.h"

namespace navsafe {
namespace agent {
namespace {

using Md = MatX<double>;

Md Random(int r, int c, Rng* rng, double scale = 1.0) {
  Md m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = scale * rng->Normal();
  return m;
}

void RandomizeParams(ParamSet<double>* ps, Rng* rng, double scale) {
  for (double& v : ps->values()) v = scale * rng->Normal();
}

// Central difference of f with respect to *x; compares with `analytic`.
void CheckGrad(const std::function<double()>& f, double* x, double analytic, const char* what,
               int index) {
  const double h = 1e-6;
  const double x0 = *x;
  *x = x0 + h;
  const double fp = f();
  *x = x0 - h;
  const double fm = f();
  *x = x0;
  const double numeric = (fp - fm) / (2 * h);
  const double tol = 1e-6 * std::max(1.0, std::abs(numeric));
  EXPECT_NEAR(analytic, numeric, tol) << what << "[" << index << "]";
}

TEST(LinearTest, ForwardMatchesHandComputed) {
  ParamSet<double> ps;
  Linear<double> l;
  l.Register(&ps, "l", 2, 1);
  ps.Finalize();
  ps.ValueMat(l.weight_handle()) << 2.0, -3.0;
  ps.ValueMat(l.bias_handle()) << 0.5;
  Md x(2, 2);
  x << 1.0, 4.0, 2.0, -1.0;  // columns (1,2) and (4,−1)
  Md y;
  l.Forward(ps, x, &y);
  EXPECT_DOUBLE_EQ(y(0, 0), 2.0 - 6.0 + 0.5);
  EXPECT_DOUBLE_EQ(y(0, 1), 8.0 + 3.0 + 0.5);
}

TEST(LinearTest, GradientsMatchFiniteDifferences) {
  Rng rng(1);
  ParamSet<double> ps;
  Linear<double> l;
  l.Register(&ps, "l", 5, 4);
  ps.Finalize();
  RandomizeParams(&ps, &rng, 0.5);
  Md x = Random(5, 3, &rng);
  const Md R = Random(4, 3, &rng);
  auto loss = [&]() {
    Md y;
    l.Forward(ps, x, &y);
    return (y.array() * R.array()).sum();
  };
  ps.ZeroGrad();
  Md dx;
  l.Backward(&ps, x, R, &dx);
  for (size_t j = 0; j < ps.size(); ++j)
    CheckGrad(loss, &ps.values()[j], ps.grads()[j], "param", int(j));
  for (int j = 0; j < x.size(); ++j) CheckGrad(loss, x.data() + j, dx.data()[j], "x", j);
}

TEST(LinearTest, BackwardAccumulates) {
  Rng rng(2);
  ParamSet<double> ps;
  Linear<double> l;
  l.Register(&ps, "l", 3, 2);
  ps.Finalize();
  RandomizeParams(&ps, &rng, 1.0);
  const Md x = Random(3, 4, &rng), dy = Random(2, 4, &rng);
  ps.ZeroGrad();
  l.Backward(&ps, x, dy, nullptr);
  const std::vector<double> once = ps.grads();
  l.Backward(&ps, x, dy, nullptr);
  for (size_t j = 0; j < once.size(); ++j) EXPECT_NEAR(ps.grads()[j], 2 * once[j], 1e-12);
}

TEST(ActivationTest, ReluAndTanhForwardBackward) {
  Md x(1, 4);
  x << -1.0, 0.0, 0.5, 2.0;
  Md r = x;
  ReluForward(&r);
  EXPECT_EQ(r(0, 0), 0.0);
  EXPECT_EQ(r(0, 1), 0.0);
  EXPECT_EQ(r(0, 2), 0.5);
  EXPECT_EQ(r(0, 3), 2.0);
  Md dy = Md::Constant(1, 4, 3.0);
  ReluBackward(r, &dy);
  EXPECT_EQ(dy(0, 0), 0.0);
  EXPECT_EQ(dy(0, 1), 0.0);
  EXPECT_EQ(dy(0, 2), 3.0);
  EXPECT_EQ(dy(0, 3), 3.0);

  Rng rng(3);
  Md t = Random(3, 3, &rng);
  const Md R = Random(3, 3, &rng);
  Md input = t;
  auto loss = [&]() {
    Md y = input;
    TanhForward(&y);
    return (y.array() * R.array()).sum();
  };
  Md y = input;
  TanhForward(&y);
  EXPECT_NEAR(y(0, 0), std::tanh(input(0, 0)), 1e-15);
  Md d = R;
  TanhBackward(y, &d);
  for (int j = 0; j < input.size(); ++j) CheckGrad(loss, input.data() + j, d.data()[j], "tanh", j);

  // ReLU away from the kink.
  Md in2 = Random(3, 3, &rng);
  for (int j = 0; j < in2.size(); ++j)
    if (std::abs(in2.data()[j]) < 0.05) in2.data()[j] = 0.3;
  auto loss2 = [&]() {
    Md y2 = in2;
    ReluForward(&y2);
    return (y2.array() * R.array()).sum();
  };
  Md y2 = in2;
  ReluForward(&y2);
  Md d2 = R;
  ReluBackward(y2, &d2);
  for (int j = 0; j < in2.size(); ++j) CheckGrad(loss2, in2.data() + j, d2.data()[j], "relu", j);
}

struct LstmFixture {
  static constexpr int kIn = 3, kCtx = 2, kH = 4, kK = 4, kB = 5;
  ParamSet<double> ps;
  Lstm<double> lstm;
  Md steps, ctx, mask, R;
  LstmFixture() {
    Rng rng(4);
    lstm.Register(&ps, "lstm", kIn, kCtx, kH);
    ps.Finalize();
    RandomizeParams(&ps, &rng, 0.6);
    steps = Random(kIn, kK * kB, &rng);
    ctx = Random(kCtx, kB, &rng);
    R = Random(kH, kB, &rng);
    // Valid steps per sample are suffixes of lengths 4, 2, 0, 1, 3 — plus
    // one gap in sample 4 to check that a general mask is honoured too.
    const int valid[kB] = {4, 2, 0, 1, 3};
    mask = Md::Zero(kK, kB);
    for (int b = 0; b < kB; ++b)
      for (int k = kK - valid[b]; k < kK; ++k) mask(k, b) = 1.0;
    mask(2, 4) = 0.0;
  }
  Md Final() {
    typename Lstm<double>::Cache c;
    lstm.Forward(ps, steps, ctx, mask, kK, kB, &c);
    return Lstm<double>::FinalH(c);
  }
};

TEST(LstmTest, GradientsMatchFiniteDifferencesWithMasking) {
  LstmFixture f;
  auto loss = [&]() { return (f.Final().array() * f.R.array()).sum(); };
  typename Lstm<double>::Cache c;
  f.lstm.Forward(f.ps, f.steps, f.ctx, f.mask, f.kK, f.kB, &c);
  f.ps.ZeroGrad();
  Md d_steps, d_ctx;
  f.lstm.Backward(&f.ps, f.steps, f.ctx, f.R, &c, &d_steps, &d_ctx);
  for (size_t j = 0; j < f.ps.size(); ++j)
    CheckGrad(loss, &f.ps.values()[j], f.ps.grads()[j], "param", int(j));
  for (int j = 0; j < f.steps.size(); ++j)
    CheckGrad(loss, f.steps.data() + j, d_steps.data()[j], "steps", j);
  for (int j = 0; j < f.ctx.size(); ++j)
    CheckGrad(loss, f.ctx.data() + j, d_ctx.data()[j], "ctx", j);
  // Masked steps get exactly zero input gradient.
  for (int k = 0; k < f.kK; ++k)
    for (int b = 0; b < f.kB; ++b)
      if (f.mask(k, b) == 0.0) {
        for (int i = 0; i < f.kIn; ++i) EXPECT_EQ(d_steps(i, k * f.kB + b), 0.0);
      }
}

TEST(LstmTest, MaskedStepsAreNeverFedAndNoStepsGiveZero) {
  LstmFixture f;
  const Md h = f.Final();
  // Sample 2 has no valid step: zero encoding.
  for (int i = 0; i < f.kH; ++i) EXPECT_EQ(h(i, 2), 0.0);
  // Garbage (even NaN) in masked steps changes nothing.
  for (int k = 0; k < f.kK; ++k)
    for (int b = 0; b < f.kB; ++b)
      if (f.mask(k, b) == 0.0) f.steps.col(k * f.kB + b).setConstant(std::nan(""));
  const Md h2 = f.Final();
  for (int j = 0; j < h.size(); ++j) EXPECT_EQ(h.data()[j], h2.data()[j]);
}

TEST(LstmTest, SuffixMaskEqualsRunningOnlyTheValidSteps) {
  LstmFixture f;
  const Md h = f.Final();
  // Sample 1 has its 2 valid steps at k = 2, 3: the same as a K = 2 run.
  Md s2(f.kIn, 2);
  s2.col(0) = f.steps.col(2 * f.kB + 1);
  s2.col(1) = f.steps.col(3 * f.kB + 1);
  const Md m2 = Md::Ones(2, 1);
  typename Lstm<double>::Cache c;
  f.lstm.Forward(f.ps, s2, f.ctx.col(1), m2, 2, 1, &c);
  const Md h1 = Lstm<double>::FinalH(c);
  for (int i = 0; i < f.kH; ++i) EXPECT_NEAR(h(i, 1), h1(i, 0), 1e-14);
}

TEST(LstmTest, OneStepMatchesHandComputedCell) {
  ParamSet<double> ps;
  Lstm<double> l;
  l.Register(&ps, "l", 1, 1, 1);
  ps.Finalize();
  // Gate rows i, f, g, o. wx = (1, 2, 3, 4), wc = (0.5,…), wh irrelevant at step 0, b = 0.1.
  double* wx = ps.values().data() + ps.entry(0).offset;
  double* wc = ps.values().data() + ps.entry(1).offset;
  double* b = ps.values().data() + ps.entry(3).offset;
  for (int g = 0; g < 4; ++g) {
    wx[g] = g + 1.0;
    wc[g] = 0.5;
    b[g] = 0.1;
  }
  Md x(1, 1), c(1, 1), m = Md::Ones(1, 1);
  x << 0.3;
  c << -0.2;
  typename Lstm<double>::Cache cache;
  l.Forward(ps, x, c, m, 1, 1, &cache);
  auto sig = [](double z) { return 1.0 / (1.0 + std::exp(-z)); };
  const double zi = 0.3 - 0.1 + 0.1, zg = 0.9 - 0.1 + 0.1, zo = 1.2 - 0.1 + 0.1;
  const double cell = sig(zi) * std::tanh(zg);  // f·c0 = 0
  EXPECT_NEAR(Lstm<double>::FinalH(cache)(0, 0), sig(zo) * std::tanh(cell), 1e-15);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
