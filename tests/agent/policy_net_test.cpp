// PolicyNet: whole-network gradient check of the PPO loss (double path),
// LSTM reading order and masking against a hand-written reference, batched
// vs per-sample inference, initialisation.
#include "navsafe/agent/policy_net.h"

#include <gtest/gtest.h>

#include <cmath>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/ppo.h"
#include "test_util.h"

namespace navsafe {
namespace agent {
namespace {

using testing::MakeLayout;
using testing::RandomObs;
using Md = MatX<double>;

NetSpec SmallSpec(pb::HumanEncoder enc) {
  NetSpec s;
  s.layout = MakeLayout(16, 5, 3);
  s.encoder = enc;
  s.lstm_hidden = 5;
  s.max_humans_read = 4;  // < max_humans: slot 4 is never read
  s.mlp_humans = 3;
  s.mlp_sizes = {7, 4};
  s.lidar_sizes = {8, 6};
  s.shared_sizes = {7};
  return s;
}

int Handle(const ParamSet<double>& ps, const std::string& name) {
  for (size_t h = 0; h < ps.entries().size(); ++h)
    if (ps.entries()[h].name == name) return int(h);
  ADD_FAILURE() << "no parameter " << name;
  return 0;
}

// Batch of B observations with human counts cycling over 0..max_humans.
Md RandomBatch(const ObsLayout& L, int B, Rng* rng) {
  Md obs(L.size, B);
  std::vector<float> o(L.size);
  for (int b = 0; b < B; ++b) {
    RandomObs(L, b % (L.max_humans + 1), rng, o.data());
    for (int j = 0; j < L.size; ++j) obs(j, b) = o[j];
    // Normalised-looking scale.
    obs.col(b).head(L.num_beams).array() -= 4.0;
  }
  return obs;
}

void CheckWholeNetworkGradient(pb::HumanEncoder enc, bool clip_value) {
  const NetSpec spec = SmallSpec(enc);
  PolicyNet<double> net(spec);
  net.Init(7);
  Rng rng(11);
  // Non-zero biases and a livelier actor so every path carries gradient.
  for (double& v : net.params().values()) v += 0.05 * rng.Normal();
  const int B = 12;
  const Md obs = RandomBatch(spec.layout, B, &rng);
  PpoScratch<double> sc;
  net.Forward(obs, &sc.ws);
  Md actions(2, B);
  std::vector<double> old_logp(B), adv(B), ret(B), old_v(B);
  for (int b = 0; b < B; ++b) {
    for (int j = 0; j < 2; ++j)
      actions(j, b) = sc.ws.mean(j, b) + std::exp(net.log_std()[j]) * rng.Normal();
    const double lp =
        GaussianLogProb(actions.col(b).data(), sc.ws.mean.col(b).data(), net.log_std().data(), 2);
    old_logp[b] = lp + 0.4 * rng.Normal();  // ratios spread across the clip range
    adv[b] = rng.Normal();
    ret[b] = rng.Normal();
    old_v[b] = sc.ws.value(0, b) + 0.3 * rng.Normal();
  }
  pb::PpoConfig cfg;
  cfg.set_clip_value(clip_value);
  cfg.set_entropy_coef(0.01);
  PpoLossInput<double> in;
  in.actions = actions.data();
  in.old_logp = old_logp.data();
  in.advantages = adv.data();
  in.returns = ret.data();
  in.old_values = old_v.data();
  in.M = B;
  in.denom = B;
  auto& ps = net.params();
  ps.ZeroGrad();
  PpoLossStats st;
  PpoLossGrad<double>(cfg, &net, obs, in, true, &sc, &st);
  EXPECT_GT(st.clip_fraction, 0.0);  // the clipped branch is exercised
  EXPECT_LT(st.clip_fraction, 1.0);
  const std::vector<double> analytic = ps.grads();
  int checked = 0, nonzero = 0;
  for (size_t e = 0; e < ps.entries().size(); ++e) {
    const auto& ent = ps.entries()[e];
    for (int k = 0; k < ent.rows * ent.cols; ++k) {
      double* x = ps.values().data() + ent.offset + k;
      const double x0 = *x, h = 1e-6;
      *x = x0 + h;
      const double fp = PpoLossGrad<double>(cfg, &net, obs, in, false, &sc, nullptr);
      *x = x0 - h;
      const double fm = PpoLossGrad<double>(cfg, &net, obs, in, false, &sc, nullptr);
      *x = x0;
      const double numeric = (fp - fm) / (2 * h);
      const double a = analytic[ent.offset + k];
      ASSERT_NEAR(a, numeric, 2e-6 * std::max(1.0, std::abs(numeric)))
          << ent.name << "[" << k << "]";
      ++checked;
      if (std::abs(a) > 1e-9) ++nonzero;
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(nonzero, checked / 2);
}

TEST(PolicyNetTest, PpoLossGradientLstm) { CheckWholeNetworkGradient(pb::ENCODER_LSTM, false); }
TEST(PolicyNetTest, PpoLossGradientLstmValueClip) {
  CheckWholeNetworkGradient(pb::ENCODER_LSTM, true);
}
TEST(PolicyNetTest, PpoLossGradientMlp) { CheckWholeNetworkGradient(pb::ENCODER_MLP, false); }
TEST(PolicyNetTest, PpoLossGradientRaw) { CheckWholeNetworkGradient(pb::ENCODER_NONE, false); }

// A scalar reference LSTM over slots n−1 … 0 (nearest last), input
// slot ⊕ robot, read straight from the parameter tensors.
VecX<double> ReferenceEncoding(const PolicyNet<double>& net, const Md& obs, int b) {
  const NetSpec& s = net.spec();
  const ObsLayout& L = s.layout;
  const auto& ps = net.params();
  const int H = s.lstm_hidden, hd = L.human_dim;
  const auto wx = ps.ValueMat(Handle(ps, "lstm.wx"));
  const auto wc = ps.ValueMat(Handle(ps, "lstm.wc"));
  const auto wh = ps.ValueMat(Handle(ps, "lstm.wh"));
  const auto bias = ps.ValueMat(Handle(ps, "lstm.b"));
  int n = 0;
  while (n < L.max_humans && obs(L.mask_offset + n, b) > 0.5) ++n;
  n = std::min(n, s.max_humans_read);
  VecX<double> h = VecX<double>::Zero(H), c = VecX<double>::Zero(H);
  auto sig = [](double z) { return 1.0 / (1.0 + std::exp(-z)); };
  for (int slot = n - 1; slot >= 0; --slot) {
    VecX<double> z = bias.col(0);
    for (int r = 0; r < 4 * H; ++r) {
      for (int j = 0; j < hd; ++j) z[r] += wx(r, j) * obs(L.humans_offset + slot * hd + j, b);
      for (int j = 0; j < ObsLayout::kRobotDim; ++j) z[r] += wc(r, j) * obs(L.robot_offset + j, b);
      for (int j = 0; j < H; ++j) z[r] += wh(r, j) * h[j];
    }
    for (int j = 0; j < H; ++j) {
      const double ig = sig(z[j]), fg = sig(z[H + j]), gg = std::tanh(z[2 * H + j]),
                   og = sig(z[3 * H + j]);
      c[j] = fg * c[j] + ig * gg;
      h[j] = og * std::tanh(c[j]);
    }
  }
  return h;
}

TEST(PolicyNetTest, LstmReadsNearestLastAndSkipsPadding) {
  const NetSpec spec = SmallSpec(pb::ENCODER_LSTM);
  PolicyNet<double> net(spec);
  net.Init(3);
  Rng rng(5);
  for (double& v : net.params().values()) v += 0.1 * rng.Normal();
  const int B = 12;
  Md obs = RandomBatch(spec.layout, B, &rng);
  typename PolicyNet<double>::Workspace ws;
  net.Forward(obs, &ws);
  const int dl = spec.lidar_sizes.back();
  for (int b = 0; b < B; ++b) {
    const VecX<double> ref = ReferenceEncoding(net, obs, b);
    for (int j = 0; j < spec.lstm_hidden; ++j)
      EXPECT_NEAR(ws.merged(dl + j, b), ref[j], 1e-12) << "sample " << b;
  }
  // Sample 0 has no human: zero encoding.
  for (int j = 0; j < spec.lstm_hidden; ++j) EXPECT_EQ(ws.merged(dl + j, 0), 0.0);
  // The order matters: swapping the two humans of sample 2 changes the code.
  const ObsLayout& L = spec.layout;
  Md swapped = obs;
  for (int j = 0; j < L.human_dim; ++j)
    std::swap(swapped(L.humans_offset + j, 2), swapped(L.humans_offset + L.human_dim + j, 2));
  typename PolicyNet<double>::Workspace ws2;
  net.Forward(swapped, &ws2);
  EXPECT_GT((ws2.merged.col(2) - ws.merged.col(2)).norm(), 1e-6);
  // Slot 4 is beyond max_humans_read = 4: changing it changes nothing.
  Md far = obs;
  far.middleRows(L.humans_offset + 4 * L.human_dim, L.human_dim).array() += 3.0;
  net.Forward(far, &ws2);
  EXPECT_EQ((ws2.mean - ws.mean).norm(), 0.0);
  EXPECT_EQ((ws2.value - ws.value).norm(), 0.0);
}

TEST(PolicyNetTest, MlpEncoderIgnoresPaddedSlotContents) {
  const NetSpec spec = SmallSpec(pb::ENCODER_MLP);
  PolicyNet<double> net(spec);
  net.Init(3);
  Rng rng(6);
  Md obs = RandomBatch(spec.layout, 6, &rng);
  typename PolicyNet<double>::Workspace ws, ws2;
  net.Forward(obs, &ws);
  // Sample 1 has one human: junk in its padded slots 1, 2 must not matter.
  const ObsLayout& L = spec.layout;
  Md junk = obs;
  junk.block(L.humans_offset + L.human_dim, 1, 2 * L.human_dim, 1).setConstant(5.0);
  net.Forward(junk, &ws2);
  EXPECT_EQ((ws2.mean.col(1) - ws.mean.col(1)).norm(), 0.0);
}

TEST(PolicyNetTest, BatchedInferenceEqualsPerSample) {
  NetSpec spec;  // the default sizes: LiDAR 360-256-128-64, LSTM 64 over 10
  spec.layout = MakeLayout(360, 21, 4);
  PolicyNet<float> net(spec);
  net.Init(1);
  Rng rng(9);
  const int B = 64;
  MatX<float> obs(spec.layout.size, B);
  std::vector<float> o(spec.layout.size);
  for (int b = 0; b < B; ++b) {
    RandomObs(spec.layout, (b * 7) % 22, &rng, o.data());
    for (int j = 0; j < spec.layout.size; ++j) obs(j, b) = o[j] / 4.0f;
  }
  typename PolicyNet<float>::Workspace batch, one;
  net.Forward(obs, &batch);
  for (int b = 0; b < B; ++b) {
    net.Forward(obs.col(b), &one);
    for (int j = 0; j < 2; ++j)
      EXPECT_NEAR(one.mean(j, 0), batch.mean(j, b), 1e-5 + 1e-5 * std::abs(batch.mean(j, b)));
    EXPECT_NEAR(one.value(0, 0), batch.value(0, b), 1e-5 + 1e-5 * std::abs(batch.value(0, b)));
  }
  // Double precision agrees with float.
  PolicyNet<double> netd(spec);
  netd.CopyParamsFrom(net);
  typename PolicyNet<double>::Workspace wd;
  netd.Forward(obs.cast<double>(), &wd);
  for (int b = 0; b < B; ++b) EXPECT_NEAR(wd.value(0, b), batch.value(0, b), 1e-4);
}

TEST(PolicyNetTest, InitIsSeededAndOrthogonal) {
  const NetSpec spec = SmallSpec(pb::ENCODER_LSTM);
  PolicyNet<double> a(spec), b(spec), c(spec);
  a.Init(42);
  b.Init(42);
  c.Init(43);
  EXPECT_EQ(a.params().values(), b.params().values());
  EXPECT_NE(a.params().values(), c.params().values());
  EXPECT_DOUBLE_EQ(a.log_std()[0], -0.5);
  EXPECT_DOUBLE_EQ(a.log_std()[1], -0.5);
  // lidar0.w is 8 × 16: orthonormal rows times √2.
  const auto w = a.params().ValueMat(Handle(a.params(), "lidar0.w"));
  const Md g = w * w.transpose();
  EXPECT_LT((g - 2.0 * Md::Identity(8, 8)).norm(), 1e-10);
  // Forget-gate bias 1, others 0.
  const auto bias = a.params().ValueMat(Handle(a.params(), "lstm.b"));
  EXPECT_EQ(bias(0, 0), 0.0);
  EXPECT_EQ(bias(spec.lstm_hidden, 0), 1.0);
}

TEST(PolicyNetTest, SpecFromConfigFollowsVariant) {
  pb::AgentConfig cfg = DefaultAgentConfig();
  const ObsLayout L = MakeLayout(360, 21, 4);
  cfg.set_variant(pb::VARIANT_RAW);
  EXPECT_EQ(MakeNetSpec(cfg, L).encoder, pb::ENCODER_NONE);
  EXPECT_EQ(MakeNetSpec(cfg, L).SemanticDim(), 0);
  cfg.set_variant(pb::VARIANT_DZ);
  const NetSpec s = MakeNetSpec(cfg, L);
  EXPECT_EQ(s.encoder, pb::ENCODER_LSTM);
  EXPECT_EQ(s.HumanSlotsRead(), 10);
  EXPECT_EQ(s.lidar_sizes, (std::vector<int>{256, 128, 64}));
  cfg.mutable_network()->set_encoder(pb::ENCODER_MLP);
  EXPECT_EQ(MakeNetSpec(cfg, L).HumanSlotsRead(), 6);
  EXPECT_EQ(MakeNetSpec(cfg, L).SemanticDim(), 32);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
