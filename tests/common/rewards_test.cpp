// Rewards (SPEC §5): every term against hand-computed values, variants,
// summing over humans, the table1 near-obstacle penalty.
#include "navsafe/common/rewards.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace navsafe {
namespace {

constexpr double kE = 2.718281828459045;

config::RewardConfig Cfg(config::RewardVariant v) {
  config::RewardConfig r;
  r.set_variant(v);
  return r;
}

HumanZoneInput Human(double d_ah, double d_sz, bool in_s, bool in_d, double d_c, double d_dz,
                     double radius) {
  HumanZoneInput h;
  h.d_ah_m = d_ah;
  h.d_sz_m = d_sz;
  h.in_static = in_s;
  h.in_dynamic = in_d;
  h.d_c_m = d_c;
  h.d_dz_m = d_dz;
  h.human_radius_m = radius;
  return h;
}

TEST(RewardsTest, ProgressBySign) {
  const config::RewardConfig r;  // defaults = the paper
  // d > 0: w_p(t) = 0.018·e^(1−t).
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.9, 0.0), 0.018 * kE, 1e-12);  // 0.048929...
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.9, 0.0), 0.04892907291226281, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.9, 1.0), 0.018, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.9, 0.5), 0.018 * 1.6487212707001282, 1e-12);
  // A tiny gain still counts (exact comparison by default).
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.0 - 1e-12, 1.0), 0.018, 1e-12);
  // d == 0: w_s; d < 0: w_n.
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 5.0, 0.3), -0.03);
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 5.0 + 1e-12, 0.3), -0.14);
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 6.0, 0.0), -0.14);
}

TEST(RewardsTest, ProgressEpsilon) {
  config::RewardConfig r;
  r.set_progress_epsilon_m(0.01);
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 4.995, 1.0), -0.03);  // |d| ≤ ε
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 5.005, 1.0), -0.03);
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.98, 1.0), 0.018, 1e-12);
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 5.02, 1.0), -0.14);
}

TEST(RewardsTest, ProgressDistanceOption) {
  config::RewardConfig r;
  r.set_progress_mode(config::PROGRESS_DISTANCE);  // gain 0.3
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.95, 0.7), 0.3 * 0.05, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.05, 0.7), -0.3 * 0.05 - 0.14, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.0, 0.7), 0.0, 1e-12);
  // A step cost: paid on every step, whatever the sign of its value.
  r.set_distance_step_cost(0.02);
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.0, 0.7), -0.02, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 4.95, 0.7), 0.3 * 0.05 - 0.02, 1e-12);
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.05, 0.7), -0.3 * 0.05 - 0.14 - 0.02, 1e-12);
  r.set_distance_step_cost(-0.02);
  EXPECT_NEAR(ProgressReward(r, 5.0, 5.0, 0.7), -0.02, 1e-12);
  // The sign rule (the paper's) ignores it.
  r.set_progress_mode(config::PROGRESS_SIGN);
  EXPECT_DOUBLE_EQ(ProgressReward(r, 5.0, 5.0, 0.7), -0.03);
}

TEST(RewardsTest, StaticZoneTerm) {
  const config::RewardConfig r;  // k_sz = −0.08
  EXPECT_NEAR(StaticZoneReward(r, 0.5, 1.0), -0.08 * 1.6487212707001282, 1e-12);
  EXPECT_NEAR(StaticZoneReward(r, 0.0, 1.2), -0.08 * kE, 1e-12);
  EXPECT_NEAR(StaticZoneReward(r, 1.5, 1.5), -0.08, 1e-12);
  EXPECT_NEAR(StaticZoneReward(r, 0.6, 1.2), -0.08 * std::sqrt(kE), 1e-12);
  EXPECT_DOUBLE_EQ(StaticZoneReward(r, 0.5, 0.0), 0.0);  // no zone
}

TEST(RewardsTest, DynamicZoneTerm) {
  const config::RewardConfig r;  // s = 0.15
  // d_dz 1.9, R 0.32 → d_dz − R = 1.58.
  EXPECT_NEAR(DynamicZoneReward(r, 0.79, 1.9, 0.32), -0.075, 1e-12);
  EXPECT_NEAR(DynamicZoneReward(r, 0.0, 1.9, 0.32), -0.15, 1e-12);
  EXPECT_NEAR(DynamicZoneReward(r, 1.58, 1.9, 0.32), 0.0, 1e-12);
  // The paper's form −(d_c·(−0.15/(d_dz − R)) + 0.15), written out.
  const double d_c = 0.4, span = 1.6 - 0.25;
  EXPECT_NEAR(DynamicZoneReward(r, d_c, 1.6, 0.25), -(d_c * (-0.15 / span) + 0.15), 1e-12);
  // Overlap (d_c < 0) is punished harder than contact.
  EXPECT_NEAR(DynamicZoneReward(r, -0.158, 1.9, 0.32), -0.15 * 1.1, 1e-12);
  // Guard: zone no larger than the body → the full penalty, finite.
  EXPECT_DOUBLE_EQ(DynamicZoneReward(r, 0.1, 0.3, 0.32), -0.15);
  EXPECT_DOUBLE_EQ(DynamicZoneReward(r, 0.1, 0.32, 0.32), -0.15);
}

TEST(RewardsTest, BaseVariantIgnoresZones) {
  const config::RewardConfig r = Cfg(config::REWARD_BASE);
  RewardInput in;
  in.prev_goal_dist_m = 3.0;
  in.goal_dist_m = 2.9;
  in.t_norm = 1.0;
  const std::vector<HumanZoneInput> hs = {Human(0.5, 1.0, true, true, 0.0, 1.9, 0.32)};
  const RewardTerms t = ComputeReward(r, in, hs);
  EXPECT_NEAR(t.progress, 0.018, 1e-12);
  EXPECT_DOUBLE_EQ(t.static_zone, 0.0);
  EXPECT_DOUBLE_EQ(t.dynamic_zone, 0.0);
  EXPECT_DOUBLE_EQ(t.arrival, 0.0);
  EXPECT_DOUBLE_EQ(t.collision, 0.0);
  EXPECT_DOUBLE_EQ(t.near_obstacle, 0.0);
  EXPECT_NEAR(t.total, 0.018, 1e-12);
}

TEST(RewardsTest, ArrivalAndCollisionKeepProgress) {
  const config::RewardConfig r = Cfg(config::REWARD_BASE);
  RewardInput in;
  in.prev_goal_dist_m = 0.55;
  in.goal_dist_m = 0.45;
  in.t_norm = 0.0;
  in.arrived = true;
  RewardTerms t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.arrival, 2.0);
  EXPECT_NEAR(t.progress, 0.018 * kE, 1e-12);
  EXPECT_NEAR(t.total, 2.0 + 0.018 * kE, 1e-12);

  in.arrived = false;
  in.collided = true;
  in.goal_dist_m = 0.6;  // moved away
  t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.arrival, 0.0);
  EXPECT_DOUBLE_EQ(t.collision, -4.0);
  EXPECT_DOUBLE_EQ(t.progress, -0.14);
  EXPECT_NEAR(t.total, -4.14, 1e-12);
}

TEST(RewardsTest, StaticVariantSumsHumansInTheirZones) {
  const config::RewardConfig r = Cfg(config::REWARD_STATIC);
  RewardInput in;
  in.prev_goal_dist_m = 4.0;
  in.goal_dist_m = 4.0;  // standing: w_s
  const std::vector<HumanZoneInput> hs = {
      Human(0.5, 1.0, true, true, 0.0, 1.9, 0.32),   // adult, inside
      Human(0.6, 1.2, true, false, 0.0, 1.8, 0.25),  // child, inside
      Human(2.0, 1.5, false, true, 1.4, 2.0, 0.30),  // elder, outside SZ
  };
  const RewardTerms t = ComputeReward(r, in, hs);
  const double expected = -0.08 * std::exp(0.5) + -0.08 * std::exp(0.5);
  EXPECT_NEAR(t.static_zone, expected, 1e-12);
  EXPECT_NEAR(t.static_zone, -0.2637954033120205, 1e-12);
  EXPECT_DOUBLE_EQ(t.dynamic_zone, 0.0);
  EXPECT_DOUBLE_EQ(t.progress, -0.03);
  EXPECT_NEAR(t.total, expected - 0.03, 1e-12);
}

TEST(RewardsTest, DynamicVariantSumsHumansInTheirZones) {
  const config::RewardConfig r = Cfg(config::REWARD_DYNAMIC);
  RewardInput in;
  in.prev_goal_dist_m = 4.0;
  in.goal_dist_m = 3.95;
  in.t_norm = 0.25;
  const std::vector<HumanZoneInput> hs = {
      Human(1.4, 1.0, false, true, 0.79, 1.9, 0.32),  // −0.075
      Human(0.9, 1.2, true, true, 0.35, 1.8, 0.25),   // −0.15·(1 − 0.35/1.55)
      Human(0.9, 1.2, true, false, 0.35, 1.8, 0.25),  // not in its DZ
  };
  const RewardTerms t = ComputeReward(r, in, hs);
  const double expected = -0.075 + -0.15 * (1.0 - 0.35 / 1.55);
  EXPECT_NEAR(t.dynamic_zone, expected, 1e-12);
  EXPECT_DOUBLE_EQ(t.static_zone, 0.0);
  const double progress = 0.018 * std::exp(0.75);
  EXPECT_NEAR(t.progress, progress, 1e-12);
  EXPECT_NEAR(t.total, expected + progress, 1e-12);
}

TEST(RewardsTest, NearObstaclePenalty) {
  config::RewardConfig r = Cfg(config::REWARD_STATIC);
  r.set_near_obstacle_penalty(-0.15);  // table1
  RewardInput in;
  in.prev_goal_dist_m = 4.0;
  in.goal_dist_m = 3.9;
  in.t_norm = 1.0;
  in.collision_distance_m = 0.315;  // threshold 1.5 × 0.315 = 0.4725
  in.min_scan_m = 0.47;
  RewardTerms t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.near_obstacle, -0.15);
  EXPECT_NEAR(t.total, 0.018 - 0.15, 1e-12);
  in.min_scan_m = 0.48;
  t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.near_obstacle, 0.0);
  EXPECT_NEAR(t.total, 0.018, 1e-12);
  // A positive magnitude means the same penalty.
  r.set_near_obstacle_penalty(0.15);
  in.min_scan_m = 0.2;
  in.collided = true;
  t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.near_obstacle, -0.15);
  EXPECT_NEAR(t.total, -4.0 + 0.018 - 0.15, 1e-12);
  // 0 = off (the paper profile).
  r.set_near_obstacle_penalty(0.0);
  t = ComputeReward(r, in, {});
  EXPECT_DOUBLE_EQ(t.near_obstacle, 0.0);
  // The factor is configurable.
  r.set_near_obstacle_penalty(-0.1);
  r.set_near_obstacle_factor(2.0);
  in.collided = false;
  in.min_scan_m = 0.62;
  EXPECT_DOUBLE_EQ(ComputeReward(r, in, {}).near_obstacle, -0.1);
  in.min_scan_m = 0.64;
  EXPECT_DOUBLE_EQ(ComputeReward(r, in, {}).near_obstacle, 0.0);
}

TEST(RewardsTest, TotalIsTheSumOfTerms) {
  config::RewardConfig r = Cfg(config::REWARD_DYNAMIC);
  r.set_near_obstacle_penalty(-0.15);
  RewardInput in;
  in.prev_goal_dist_m = 1.0;
  in.goal_dist_m = 1.1;
  in.collided = true;
  in.min_scan_m = 0.1;
  const std::vector<HumanZoneInput> hs = {Human(0.35, 1.0, true, true, -0.27, 1.9, 0.32)};
  const RewardTerms t = ComputeReward(r, in, hs);
  EXPECT_NEAR(
      t.total,
      t.arrival + t.collision + t.progress + t.static_zone + t.dynamic_zone + t.near_obstacle,
      1e-15);
  EXPECT_NEAR(t.total, -4.0 - 0.14 - 0.15 * (1.0 + 0.27 / 1.58) - 0.15, 1e-12);
}

}  // namespace
}  // namespace navsafe
