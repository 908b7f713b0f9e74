// ObsNormalizer: statistics against hand-computed values (valid human slots
// only, one-hot and mask untouched), parallel merge equals one big batch,
// clipping, padded slots stay zero, proto round trip and bad state.
#include "navsafe/agent/normalizer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"

namespace navsafe {
namespace agent {
namespace {

using testing::MakeLayout;
using testing::RandomObs;

TEST(RunningStatsTest, MergeEqualsOneBatch) {
  RunningStats a;
  a.Reset(1);
  a.Merge(2, {1.0}, {1.0});        // values 0, 2
  a.Merge(3, {4.0}, {2.0 / 3.0});  // values 3, 4, 5
  // All five: 0 2 3 4 5 → mean 2.8, var = (7.84+0.64+0.04+1.44+4.84)/5 = 2.96.
  EXPECT_DOUBLE_EQ(a.count, 5.0);
  EXPECT_NEAR(a.mean[0], 2.8, 1e-12);
  EXPECT_NEAR(a.var[0], 2.96, 1e-12);
}

TEST(ObsNormalizerTest, IdentityBeforeFirstUpdate) {
  const ObsLayout L = MakeLayout(4, 3, 2);
  ObsNormalizer n;
  n.Init(L, 3, 10.0, true);
  Rng rng(1);
  std::vector<float> o(L.size), out(L.size);
  RandomObs(L, 2, &rng, o.data());
  n.Normalize(o.data(), 1, out.data());
  EXPECT_EQ(o, out);
}

TEST(ObsNormalizerTest, HumanStatsPoolValidSlotsOnly) {
  const ObsLayout L = MakeLayout(2, 3, 2);
  ObsNormalizer n;
  n.Init(L, 3, 10.0, true);
  std::vector<float> obs(2 * L.size, 0.0f);
  // Obs 0: humans in slots 0, 1 with feature-0 values 1, 3.
  // Obs 1: one human, feature 0 = 5; slot 1 padded (zeros) must not count.
  auto h = [&](int r, int s) {
    return obs.data() + r * L.size + L.humans_offset + s * L.human_dim;
  };
  h(0, 0)[0] = 1;
  h(0, 1)[0] = 3;
  h(1, 0)[0] = 5;
  obs[0 * L.size + L.mask_offset + 0] = 1;
  obs[0 * L.size + L.mask_offset + 1] = 1;
  obs[1 * L.size + L.mask_offset + 0] = 1;
  // One-hot entries set to 1 (must be left alone).
  h(0, 0)[ObsLayout::kHumanContinuous] = 1;
  // Scan: beam 0 values 2, 4.
  obs[L.scan_offset] = 2;
  obs[L.size + L.scan_offset] = 4;
  n.Update(obs.data(), 2);
  EXPECT_DOUBLE_EQ(n.human().count, 3.0);
  EXPECT_NEAR(n.human().mean[0], 3.0, 1e-12);
  EXPECT_NEAR(n.human().var[0], 8.0 / 3.0, 1e-12);
  EXPECT_NEAR(n.scan().mean[0], 3.0, 1e-12);
  EXPECT_NEAR(n.scan().var[0], 1.0, 1e-12);
  std::vector<float> out(obs.size());
  n.Normalize(obs.data(), 2, out.data());
  auto ho = [&](int r, int s) {
    return out.data() + r * L.size + L.humans_offset + s * L.human_dim;
  };
  EXPECT_NEAR(ho(1, 0)[0], (5.0 - 3.0) / std::sqrt(8.0 / 3.0 + 1e-8), 1e-5);
  EXPECT_NEAR(out[L.scan_offset], -1.0, 1e-5);
  // One-hot, mask and padded slots unchanged.
  EXPECT_EQ(ho(0, 0)[ObsLayout::kHumanContinuous], 1.0f);
  EXPECT_EQ(out[L.mask_offset], 1.0f);
  for (int j = 0; j < L.human_dim; ++j) {
    EXPECT_EQ(ho(1, 1)[j], 0.0f);
    EXPECT_EQ(ho(0, 2)[j], 0.0f);
  }
}

TEST(ObsNormalizerTest, IncrementalEqualsBatchAndClips) {
  const ObsLayout L = MakeLayout(8, 5, 3);
  Rng rng(2);
  std::vector<float> obs(40 * L.size);
  for (int r = 0; r < 40; ++r) RandomObs(L, r % 6, &rng, obs.data() + r * L.size);
  ObsNormalizer a, b;
  a.Init(L, 4, 1.5, true);
  b.Init(L, 4, 1.5, true);
  a.Update(obs.data(), 40);
  for (int r = 0; r < 40; r += 8) b.Update(obs.data() + r * L.size, 8);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(a.scan().mean[j], b.scan().mean[j], 1e-9);
    EXPECT_NEAR(a.scan().var[j], b.scan().var[j], 1e-9);
  }
  for (int j = 0; j < ObsLayout::kHumanContinuous; ++j) {
    EXPECT_NEAR(a.human().mean[j], b.human().mean[j], 1e-9);
    EXPECT_NEAR(a.human().var[j], b.human().var[j], 1e-9);
  }
  std::vector<float> out(obs.size());
  a.Normalize(obs.data(), 40, out.data());
  for (float v : out) EXPECT_LE(std::abs(v), 1.5f);
}

TEST(ObsNormalizerTest, NonFiniteObservationsNeverPoisonTheStats) {
  const ObsLayout L = MakeLayout(4, 3, 2);
  ObsNormalizer n;
  n.Init(L, 3, 10.0, true);
  std::vector<float> obs(3 * L.size, 1.0f);
  for (int r = 0; r < 3; ++r) obs[r * L.size] = float(r);  // beam 0: 0, 1, 2
  obs[1 * L.size + L.robot_offset] = std::nanf("");
  n.Update(obs.data(), 3);
  EXPECT_EQ(n.rejected_rows(), 1u);
  EXPECT_DOUBLE_EQ(n.scan().count, 2.0);
  EXPECT_NEAR(n.scan().mean[0], 1.0, 1e-12);  // rows 0 and 2 only
  std::vector<float> out(obs.size());
  n.Normalize(obs.data(), 3, out.data());
  EXPECT_EQ(out[1 * L.size + L.robot_offset], 0.0f);
  for (float v : out) EXPECT_TRUE(std::isfinite(v));
}

TEST(ObsNormalizerTest, ProtoRoundTripAndBadState) {
  const ObsLayout L = MakeLayout(8, 5, 3);
  Rng rng(3);
  std::vector<float> obs(10 * L.size);
  for (int r = 0; r < 10; ++r) RandomObs(L, r % 6, &rng, obs.data() + r * L.size);
  ObsNormalizer a;
  a.Init(L, 5, 10, true);
  a.Update(obs.data(), 10);
  pb::NormalizerState st;
  a.ToProto(&st);
  ObsNormalizer b;
  b.Init(L, 5, 10, true);
  ASSERT_TRUE(b.FromProto(st).ok());
  std::vector<float> oa(obs.size()), ob(obs.size());
  a.Normalize(obs.data(), 10, oa.data());
  b.Normalize(obs.data(), 10, ob.data());
  EXPECT_EQ(oa, ob);

  pb::NormalizerState bad = st;
  bad.mutable_scan()->set_var(2, -1.0);
  Status s = b.FromProto(bad);
  EXPECT_EQ(s.code(), Status::kCorrupt);
  EXPECT_NE(s.message().find("scan"), std::string::npos) << s.message();
  bad = st;
  bad.mutable_human()->set_mean(0, std::nan(""));
  EXPECT_FALSE(b.FromProto(bad).ok());
  bad = st;
  bad.mutable_robot()->add_mean(0.0);
  EXPECT_EQ(b.FromProto(bad).code(), Status::kInvalidArgument);
  ObsNormalizer c;
  c.Init(MakeLayout(9, 5, 3), 5, 10, true);  // different beam count
  EXPECT_EQ(c.FromProto(st).code(), Status::kInvalidArgument);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
