#include "navsafe/common/env.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <vector>

#include <cmath>

#include "navsafe/common/vec_env.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;

std::shared_ptr<Scenario> EmptyScenario(const Model& m, Vec2 start, double heading, Vec2 goal) {
  auto sc = std::make_shared<Scenario>();
  std::shared_ptr<const StaticWorld> w;
  EXPECT_TRUE(BuildConfigWorld(m, &w).ok());
  sc->world = w;
  sc->robot_start = start;
  sc->robot_heading_rad = heading;
  sc->goal = goal;
  sc->name = "inline";
  return sc;
}

TEST(KinematicsTest, StraightAndArc) {
  RobotState s;
  s.pos = {1, 2};
  s.theta_rad = M_PI / 2;
  RobotState n = IntegrateUnicycle(s, Action{0.5, 0.0}, 0.1);
  EXPECT_NEAR(n.pos.x, 1.0, 1e-12);
  EXPECT_NEAR(n.pos.y, 2.05, 1e-12);
  // Quarter circle of radius 1: v = 1, w = 1, dt = π/2 from heading 0.
  s.pos = {0, 0};
  s.theta_rad = 0;
  n = IntegrateUnicycle(s, Action{1.0, 1.0}, M_PI / 2);
  EXPECT_NEAR(n.pos.x, 1.0, 1e-12);
  EXPECT_NEAR(n.pos.y, 1.0, 1e-12);
  EXPECT_NEAR(n.theta_rad, M_PI / 2, 1e-12);
  EXPECT_DOUBLE_EQ(n.v_mps, 1.0);
}

TEST(KinematicsTest, ClampAndReject) {
  auto m = LoadProfile("paper");
  bool clamped, rejected;
  Action a = SanitizeAction(m->cfg.robot(), Action{5.0, -3.0}, &clamped, &rejected);
  EXPECT_TRUE(clamped);
  EXPECT_FALSE(rejected);
  EXPECT_DOUBLE_EQ(a.v_mps, 0.6);
  EXPECT_NEAR(a.w_radps, -M_PI / 6, 1e-12);
  a = SanitizeAction(m->cfg.robot(), Action{NAN, 0.1}, &clamped, &rejected);
  EXPECT_TRUE(rejected);
  EXPECT_DOUBLE_EQ(a.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(a.w_radps, 0.0);
  a = SanitizeAction(m->cfg.robot(), Action{0.3, INFINITY}, &clamped, &rejected);
  EXPECT_TRUE(rejected);
  a = SanitizeAction(m->cfg.robot(), Action{0.3, 0.1}, &clamped, &rejected);
  EXPECT_FALSE(clamped);
  EXPECT_FALSE(rejected);
}

TEST(EnvTest, NanCommandNeverReachesState) {
  auto m = LoadProfile("paper");
  Env env(m);
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {5, 5}, 0, {20, 5}), 1, 0).ok());
  StepInfo info = env.Step(Action{NAN, NAN});
  EXPECT_TRUE(info.action_rejected);
  EXPECT_TRUE(std::isfinite(env.state().robot.pos.x));
  EXPECT_DOUBLE_EQ(env.state().robot.pos.x, 5.0);
  EXPECT_EQ(env.counters().actions_nonfinite, 1u);
  info = env.Step(Action{100, 0});
  EXPECT_TRUE(info.action_clamped);
  EXPECT_DOUBLE_EQ(info.applied.v_mps, 0.6);
  EXPECT_NEAR(env.state().robot.pos.x, 5.06, 1e-12);
  EXPECT_EQ(env.counters().actions_clamped, 1u);
}

TEST(EnvTest, ReachesGoalWithArrivalReward) {
  auto m = LoadProfile("paper");
  Env env(m);
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {5, 5}, 0, {7, 5}), 1, 0).ok());
  StepInfo info;
  int steps = 0;
  do {
    info = env.Step(Action{0.6, 0});
    ++steps;
  } while (!info.done && steps < 100);
  EXPECT_EQ(info.outcome, Outcome::kSuccess);
  EXPECT_DOUBLE_EQ(info.reward.arrival, 2.0);
  // 2 m at 0.06 m/step, goal radius 0.5: crossing 1.5 m takes 26 steps.
  EXPECT_EQ(steps, 26);
  EXPECT_NEAR(env.state().path_length_m, 26 * 0.06, 1e-9);
  EXPECT_GT(info.reward.progress, 0.0);
  EXPECT_DOUBLE_EQ(info.reward.total, info.reward.arrival + info.reward.progress);
  // A finished env does not move again.
  StepInfo again = env.Step(Action{0.6, 0});
  EXPECT_EQ(again.outcome, Outcome::kAborted);
  EXPECT_EQ(env.state().step, 26);
}

TEST(EnvTest, WallCollisionByLaserRule) {
  auto m = LoadProfile("paper");
  Env env(m);
  // Facing the x = 0 wall from 1 m away.
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {1.0, 10}, M_PI, {20, 10}), 1, 0).ok());
  StepInfo info;
  int steps = 0;
  do {
    info = env.Step(Action{0.6, 0});
    ++steps;
  } while (!info.done && steps < 100);
  EXPECT_EQ(info.outcome, Outcome::kCollision);
  EXPECT_DOUBLE_EQ(info.reward.collision, -4.0);
  EXPECT_LT(info.min_scan_m, 0.3);
  // 1 m − 0.06·k < 0.3 first at k = 12.
  EXPECT_EQ(steps, 12);
  EXPECT_FALSE(info.truncated);
}

// The step's min_scan_m is the smallest range of the scan it produced,
// wherever that beam is (the minimum is taken in lanes): a robot turning in
// place beside a wall moves its nearest beam round the whole scan.
TEST(EnvTest, MinScanIsTheSmallestRangeOfTheScan) {
  auto m = LoadProfile("paper");
  Env env(m);
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {1.2, 10}, 0.0, {20, 10}), 1, 0).ok());
  const int beams = env.layout().num_beams;
  std::set<int> nearest;
  for (int k = 0; k < 60; ++k) {
    const StepInfo info = env.Step(Action{0.0, M_PI / 6});
    ASSERT_FALSE(info.done);
    const float* scan = env.scan();
    const float* lo = std::min_element(scan, scan + beams);
    EXPECT_EQ(info.min_scan_m, double(*lo)) << "step " << k;
    nearest.insert(int(lo - scan));
  }
  EXPECT_GE(nearest.size(), 8u);  // the minimum visited many lanes and beams
}

TEST(EnvTest, SafetyStopKeepsTheRobotOffAWallItDrivesAt) {
  // The wall test above with robot.safety_stop: full speed at the wall
  // every step, and the robot stops short instead of colliding.
  auto m = LoadProfile("paper");
  ASSERT_FALSE(m->cfg.robot().safety_stop());  // off by default: the paper
  m->cfg.mutable_robot()->set_safety_stop(true);
  const double need = m->cfg.robot().collision_distance_m() + m->cfg.robot().safety_stop_margin_m();
  Env env(m);
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {1.0, 10}, M_PI, {20, 10}), 1, 0).ok());
  StepInfo info;
  for (int k = 0; k < 100; ++k) {
    info = env.Step(Action{0.6, 0});
    ASSERT_FALSE(info.done) << "step " << k;
    EXPECT_GE(info.min_scan_m, m->cfg.robot().collision_distance_m());
  }
  // It crept up to the clearance and holds there.
  EXPECT_NEAR(env.state().robot.pos.x, need, 0.01);
  EXPECT_LT(info.applied.v_mps, 0.01);
  EXPECT_GT(env.counters().safety_stops, 80u);
  // The turn is kept; once it faces away, driving on is not slowed.
  info = env.Step(Action{0.6, 0.5});
  EXPECT_DOUBLE_EQ(info.applied.w_radps, 0.5);
  for (int k = 0; k < 59; ++k) env.Step(Action{0.0, M_PI / 6});  // 0.05 + 59 · π/60 ≈ π
  EXPECT_GT(std::cos(env.state().robot.theta_rad), 0.99);
  const uint64_t stops = env.counters().safety_stops;
  info = env.Step(Action{0.6, 0});
  EXPECT_DOUBLE_EQ(info.applied.v_mps, 0.6);
  EXPECT_EQ(env.counters().safety_stops, stops);
}

TEST(EnvTest, SafetyStopDoesNotDriveIntoAStandingPerson) {
  auto m = LoadProfile("paper");
  m->cfg.mutable_robot()->set_safety_stop(true);
  Env env(m);
  auto sc = EmptyScenario(*m, {5, 10}, 0, {25, 10});
  HumanSpec h;
  h.class_index = 2;
  h.start = {7, 10};
  h.desired_speed_mps = 0.0;  // standing
  sc->humans.push_back(h);
  ASSERT_TRUE(env.Reset(sc, 3, 0).ok());
  for (int k = 0; k < 60; ++k) {
    const StepInfo info = env.Step(Action{0.6, 0});
    ASSERT_FALSE(info.done) << "step " << k;
    EXPECT_FALSE(info.geometric_contact);
  }
  EXPECT_GT(env.counters().safety_stops, 0u);
}

TEST(EnvTest, HumanCollisionAndGeometricContactAgree) {
  auto m = LoadProfile("paper");
  Env env(m);
  auto sc = EmptyScenario(*m, {5, 10}, 0, {25, 10});
  HumanSpec h;
  h.class_index = 2;  // elder, nearly still
  h.start = {7, 10};
  h.waypoints = {{7, 10.01}};
  sc->humans.push_back(h);
  ASSERT_TRUE(env.Reset(sc, 3, 0).ok());
  StepInfo info;
  int steps = 0;
  do {
    info = env.Step(Action{0.6, 0});
    ++steps;
  } while (!info.done && steps < 100);
  EXPECT_EQ(info.outcome, Outcome::kCollision);
  EXPECT_TRUE(info.laser_collision);
  EXPECT_TRUE(info.geometric_contact);
}

TEST(EnvTest, TimeoutIsTruncation) {
  auto m = LoadProfile("paper");
  Env env(m);
  auto sc = EmptyScenario(*m, {5, 5}, 0, {20, 5});
  sc->max_steps = 10;
  ASSERT_TRUE(env.Reset(sc, 1, 0).ok());
  StepInfo info;
  for (int i = 0; i < 10; ++i) info = env.Step(Action{0, 0});
  EXPECT_TRUE(info.done);
  EXPECT_TRUE(info.truncated);
  EXPECT_EQ(info.outcome, Outcome::kTimeout);
  // Standing still: w_s every step.
  EXPECT_DOUBLE_EQ(info.reward.progress, -0.03);
}

TEST(EnvTest, ZoneRewardsOnlyInTheirVariant) {
  for (auto variant : {config::REWARD_BASE, config::REWARD_STATIC, config::REWARD_DYNAMIC}) {
    auto m = LoadProfile("paper");
    m->cfg.mutable_reward()->set_variant(variant);
    Env env(m);
    auto sc = EmptyScenario(*m, {5, 10}, 0, {25, 10});
    HumanSpec h;
    h.class_index = 0;
    h.start = {5.6, 10.6};  // 0.85 m away: inside the adult's 1 m zone
    h.waypoints = {{5.6, 10.6}};
    sc->humans.push_back(h);
    ASSERT_TRUE(env.Reset(sc, 3, 0).ok());
    StepInfo info = env.Step(Action{0.0, 0});
    ASSERT_TRUE(env.derived()[0].in_static);
    if (variant == config::REWARD_STATIC) {
      EXPECT_LT(info.reward.static_zone, 0.0);
    } else {
      EXPECT_DOUBLE_EQ(info.reward.static_zone, 0.0);
    }
    if (variant == config::REWARD_DYNAMIC) {
      EXPECT_LT(info.reward.dynamic_zone, 0.0);
    } else {
      EXPECT_DOUBLE_EQ(info.reward.dynamic_zone, 0.0);
    }
    EXPECT_NEAR(info.reward.total,
                info.reward.arrival + info.reward.collision + info.reward.progress +
                    info.reward.static_zone + info.reward.dynamic_zone + info.reward.near_obstacle,
                1e-12);
  }
}

// A class's reward_zone_m widens the zone its rewards use, and only that: the
// zone flags the statistics and the observation read keep static_zone_m.
TEST(EnvTest, RewardZoneWidensOnlyTheRewardsOfItsClass) {
  for (auto variant : {config::REWARD_STATIC, config::REWARD_DYNAMIC}) {
    auto base = LoadProfile("paper");
    config::EnvConfig cfg = base->cfg;
    cfg.mutable_reward()->set_variant(variant);
    auto wide = std::make_shared<Model>();
    cfg.mutable_pedestrians()->mutable_classes(2)->set_reward_zone_m(4.0);
    ASSERT_TRUE(BuildModel(cfg, "wide", wide.get()).ok());
    ASSERT_DOUBLE_EQ(wide->classes[2].reward_zone_m, 4.0);
    ASSERT_DOUBLE_EQ(wide->classes[0].reward_zone_m, wide->classes[0].static_zone_m);
    cfg.mutable_pedestrians()->mutable_classes(2)->clear_reward_zone_m();
    auto spec = std::make_shared<Model>();
    ASSERT_TRUE(BuildModel(cfg, "spec", spec.get()).ok());
    for (const int cls : {0, 2}) {
      std::vector<StepInfo> infos;
      std::vector<std::vector<float>> obs;
      for (const auto& m : {spec, wide}) {
        Env env(m);
        auto sc = EmptyScenario(*m, {5, 10}, 0, {25, 10});
        HumanSpec h;
        h.class_index = cls;
        h.start = {8, 10};  // 3 m ahead: outside every SPEC zone, inside 4 m
        h.desired_speed_mps = 0.0;
        sc->humans.push_back(h);
        ASSERT_TRUE(env.Reset(sc, 3, 0).ok());
        infos.push_back(env.Step(Action{0.0, 0}));
        EXPECT_FALSE(env.derived()[0].in_static);
        EXPECT_FALSE(env.derived()[0].in_dynamic);
        obs.emplace_back(env.observation(), env.observation() + env.layout().size);
      }
      const double spec_zone = infos[0].reward.static_zone + infos[0].reward.dynamic_zone;
      const double wide_zone = infos[1].reward.static_zone + infos[1].reward.dynamic_zone;
      EXPECT_DOUBLE_EQ(spec_zone, 0.0);
      if (cls == 2) {
        EXPECT_LT(wide_zone, 0.0) << "variant " << variant;
      } else {
        EXPECT_DOUBLE_EQ(wide_zone, 0.0);
      }
      EXPECT_EQ(obs[0], obs[1]) << "the policy is told the same";
    }
  }
}

TEST(EnvTest, NearObstaclePenaltyInTable1) {
  auto m = LoadProfile("table1");
  Env env(m);
  // 0.4 m from the wall: inside 1.5 × 0.315, outside 0.315.
  ASSERT_TRUE(env.Reset(EmptyScenario(*m, {0.4 + 1e-3, 10}, 0, {20, 10}), 1, 0).ok());
  StepInfo info = env.Step(Action{0.0, 0});
  EXPECT_FALSE(info.done);
  EXPECT_DOUBLE_EQ(info.reward.near_obstacle, -0.15);
}

TEST(EnvTest, ObservationLayout) {
  auto m = LoadProfile("paper");
  Env env(m);
  auto sc = EmptyScenario(*m, {10, 10}, M_PI / 2, {10, 20});
  // Far child first in the list, near elder second: slots are sorted.
  HumanSpec far_child{1, {10, 14}, {{10, 14.001}}, WaypointMode::kLoop};
  HumanSpec near_elder{2, {12, 10}, {{12, 10.001}}, WaypointMode::kLoop};
  HumanSpec out_of_range{0, {30, 25}, {{30, 25.001}}, WaypointMode::kLoop};
  sc->humans = {far_child, near_elder, out_of_range};
  ASSERT_TRUE(env.Reset(sc, 1, 0).ok());
  const ObsLayout& l = env.layout();
  EXPECT_EQ(l.size, 360 + 21 * 12 + 21 + 10);
  const float* o = env.observation();
  const float* s0 = o + l.humans_offset;
  const float* s1 = s0 + l.human_dim;
  // Heading +y: the elder at +x world is to the robot's right (y < 0).
  EXPECT_NEAR(s0[0], 0.0, 1e-5);
  EXPECT_NEAR(s0[1], -2.0, 1e-5);
  EXPECT_NEAR(s0[5], 2.0, 1e-5);
  EXPECT_NEAR(s0[6], 1.5, 1e-6);     // elder static zone
  EXPECT_NEAR(s0[7], 1.8, 1e-6);     // r_a + r_z
  EXPECT_FLOAT_EQ(s0[8 + 2], 1.0f);  // one-hot elder
  EXPECT_FLOAT_EQ(s0[8 + 0] + s0[8 + 1] + s0[8 + 3], 0.0f);
  EXPECT_NEAR(s1[0], 4.0, 1e-5);  // child ahead
  EXPECT_FLOAT_EQ(s1[8 + 1], 1.0f);
  EXPECT_FLOAT_EQ(o[l.mask_offset + 0], 1.0f);
  EXPECT_FLOAT_EQ(o[l.mask_offset + 1], 1.0f);
  EXPECT_FLOAT_EQ(o[l.mask_offset + 2], 0.0f);  // 25+ m away: not observed
  for (int k = 2 * l.human_dim; k < l.max_humans * l.human_dim; ++k) {
    ASSERT_FLOAT_EQ(o[l.humans_offset + k], 0.0f);
  }
  const float* r = o + l.robot_offset;
  EXPECT_NEAR(r[0], 10.0, 1e-5);  // d_ag
  EXPECT_NEAR(r[6], 0.0, 1e-5);   // goal straight ahead
  EXPECT_NEAR(r[7], 1.0, 1e-5);
  EXPECT_FLOAT_EQ(r[9], 0.0f);
  // Beam 0 points to heading − π/2 (the robot's right: +x world), where the
  // elder stands 2 m away: range 2 − 0.3.
  EXPECT_NEAR(o[0], 1.7, 1e-3);
}

TEST(ObservationTest, HumanRangeHidesFartherPeopleFromTheSemanticStreamOnly) {
  // The semantic-stream ablation of navsafe-bench-policy --human-range.
  std::vector<float> full;
  for (double range : {15.0, 3.0, 0.001}) {
    auto m = LoadProfile("paper");
    m->cfg.mutable_observation()->set_human_range_m(range);
    Env env(m);
    auto sc = EmptyScenario(*m, {10, 10}, M_PI / 2, {10, 20});
    sc->humans = {HumanSpec{1, {10, 14}, {{10, 14.001}}, WaypointMode::kLoop},   // 4 m
                  HumanSpec{2, {12, 10}, {{12, 10.001}}, WaypointMode::kLoop}};  // 2 m
    ASSERT_TRUE(env.Reset(sc, 1, 0).ok());
    const ObsLayout& l = env.layout();
    const float* o = env.observation();
    const int seen = int(o[l.mask_offset]) + int(o[l.mask_offset + 1]);
    EXPECT_EQ(seen, range > 10 ? 2 : range > 1 ? 1 : 0) << range;
    if (range > 1) {
      EXPECT_NEAR(o[l.humans_offset + 5], 2.0, 1e-5);  // the elder stays
    }
    if (full.empty()) full.assign(o, o + l.num_beams);
    for (int b = 0; b < l.num_beams; ++b) ASSERT_EQ(o[b], full[b]);  // the scan still shows them
  }
}

constexpr uint64_t kGoldenHash = 9566063637843983899ULL;

uint64_t RunHash(const std::shared_ptr<Model>& m, uint64_t seed, int steps) {
  VecEnvOptions opt;
  opt.num_envs = 3;
  opt.base_seed = seed;
  opt.num_humans = 15;
  VecEnv venv(m, opt);
  EXPECT_TRUE(venv.ResetAll().ok());
  std::vector<Action> acts(3);
  uint64_t h = 0;
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < 3; ++i) {
      acts[i] = Action{0.4 + 0.1 * i, 0.2 * std::sin(0.05 * t + i)};
    }
    venv.Step(acts.data());
    for (int i = 0; i < 3; ++i) h = h * 1099511628211ULL ^ venv.env(i).StateHash();
  }
  return h;
}

TEST(DeterminismTest, SameSeedSameHashDifferentSeedDifferent) {
  auto m = LoadProfile("table1");
  const uint64_t a = RunHash(m, 42, 600);
  const uint64_t b = RunHash(m, 42, 600);
  const uint64_t c = RunHash(m, 43, 600);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::printf("determinism hash (table1, seed 42, 3 envs x 600 steps, 15 humans): %llu\n",
              static_cast<unsigned long long>(a));
  // Golden value: holds because common/ is built at -march=x86-64-v3 with
  // -ffp-contract=off and draws only from our own samplers. A change to the
  // physics, the sensor or the scenario generator changes it on purpose:
  // update it in the same commit and say why.
  EXPECT_EQ(a, kGoldenHash);
}

}  // namespace
}  // namespace navsafe

namespace navsafe {
namespace {

TEST(ObservationTest, ClassPermutationRelabelsOnlyWhatTheAgentIsTold) {
  auto m = testing::LoadProfile("paper");
  // adult→elder, child→child, elder→adult.
  for (int k : {2, 1, 0}) m->cfg.mutable_observation()->add_class_permutation(k);
  Env env(m);
  auto sc = std::make_shared<Scenario>();
  std::shared_ptr<const StaticWorld> w;
  ASSERT_TRUE(BuildConfigWorld(*m, &w).ok());
  sc->world = w;
  sc->robot_start = {10, 10};
  sc->goal = {20, 10};
  sc->humans = {HumanSpec{2, {12, 10}, {{12, 10.001}}, WaypointMode::kLoop}};  // an elder
  ASSERT_TRUE(env.Reset(sc, 1, 0).ok());
  const float* s0 = env.observation() + env.layout().humans_offset;
  EXPECT_FLOAT_EQ(s0[8 + 0], 1.0f);  // told: adult
  EXPECT_FLOAT_EQ(s0[8 + 2], 0.0f);
  EXPECT_NEAR(s0[6], 1.0, 1e-6);  // the adult's zone radius
  // and the adult's body radius: a per-class radius would name the elder.
  EXPECT_NEAR(s0[4], m->classes[0].radius_m, 1e-6);
  ASSERT_NE(m->classes[0].radius_m, m->classes[2].radius_m);
  {
    auto keep = std::make_shared<Model>(*m);
    keep->cfg.mutable_observation()->set_class_permutation_keeps_radius(true);
    Env kept(keep);
    ASSERT_TRUE(kept.Reset(sc, 1, 0).ok());
    const float* k0 = kept.observation() + kept.layout().humans_offset;
    EXPECT_NEAR(k0[4], m->classes[2].radius_m, 1e-6);  // the true body
    EXPECT_FLOAT_EQ(k0[8 + 0], 1.0f);                  // still told: adult
  }
  // The world keeps the truth: the elder's 1.5 m static zone.
  EXPECT_TRUE(env.derived()[0].in_static == (2.0 < 1.5));
  EXPECT_EQ(env.state().humans[0].class_index, 2);

  config::EnvConfig bad = m->cfg;
  bad.mutable_observation()->set_class_permutation(0, 1);  // {1, 1, 0}
  Model out;
  Status st = BuildModel(bad, "perm.pbtxt", &out);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("class_permutation"), std::string::npos);
}

TEST(ObservationTest, PerEpisodePermutationIsSeededAndLeavesTheWorldAlone) {
  auto m = testing::LoadProfile("table1");
  auto shuffled = std::make_shared<Model>();
  config::EnvConfig c = m->cfg;
  c.mutable_observation()->set_class_permutation_per_episode(true);
  ASSERT_TRUE(BuildModel(c, "shuffle", shuffled.get()).ok());
  std::shared_ptr<const StaticWorld> w;
  ASSERT_TRUE(BuildConfigWorld(*m, &w).ok());
  Env plain(m), a(shuffled), b(shuffled);
  std::set<std::vector<int>> seen;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    auto sc = std::make_shared<Scenario>();
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, w, PaperBenchmarkSet(), seed, sc.get()).ok());
    ASSERT_TRUE(plain.Reset(sc, seed, seed).ok());
    ASSERT_TRUE(a.Reset(sc, seed, seed).ok());
    ASSERT_TRUE(b.Reset(sc, seed, seed).ok());
    std::vector<int> view;
    for (int k = 0; k < 3; ++k) {
      view.push_back(a.told_class(k));
      EXPECT_EQ(a.told_class(k), b.told_class(k));  // the seed decides
      EXPECT_EQ(plain.told_class(k), k);
    }
    std::vector<int> sorted = view;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(sorted, (std::vector<int>{0, 1, 2}));
    seen.insert(view);
    // The slot of the nearest human carries the told class's one-hot.
    const float* h = a.observation() + a.layout().humans_offset;
    const int nearest_true = [&] {
      int best = 0;
      for (size_t i = 1; i < a.derived().size(); ++i) {
        if (a.derived()[i].d_ah_m < a.derived()[best].d_ah_m) best = static_cast<int>(i);
      }
      return a.state().humans[best].class_index;
    }();
    EXPECT_FLOAT_EQ(h[ObsLayout::kHumanContinuous + a.told_class(nearest_true)], 1.0f);
    // Physics and sensing are untouched: same trajectory under the same actions.
    for (int t = 0; t < 20; ++t) {
      plain.Step(Action{0.5, 0.1});
      a.Step(Action{0.5, 0.1});
    }
    EXPECT_EQ(plain.StateHash(), a.StateHash());
  }
  EXPECT_GE(seen.size(), 5u);  // 6 permutations of 3 classes, 60 draws
}

TEST(ObservationTest, DerangementMovesEveryClassAndNeedsThePerEpisodeShuffle) {
  auto m = testing::LoadProfile("table1");
  config::EnvConfig c = m->cfg;
  c.mutable_observation()->set_class_permutation_derangement(true);
  Model bad;
  Status st = BuildModel(c, "derange", &bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("class_permutation_per_episode"), std::string::npos) << st.message();

  c.mutable_observation()->set_class_permutation_per_episode(true);
  auto deranged = std::make_shared<Model>();
  ASSERT_TRUE(BuildModel(c, "derange", deranged.get()).ok());
  std::shared_ptr<const StaticWorld> w;
  ASSERT_TRUE(BuildConfigWorld(*m, &w).ok());
  Env plain(m), a(deranged);
  std::map<std::vector<int>, int> seen;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    auto sc = std::make_shared<Scenario>();
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, w, PaperBenchmarkSet(), seed, sc.get()).ok());
    ASSERT_TRUE(plain.Reset(sc, seed, seed).ok());
    ASSERT_TRUE(a.Reset(sc, seed, seed).ok());
    std::vector<int> view;
    for (int k = 0; k < 3; ++k) {
      view.push_back(a.told_class(k));
      EXPECT_NE(a.told_class(k), k) << "seed " << seed;
    }
    ++seen[view];
    for (int t = 0; t < 10; ++t) {
      plain.Step(Action{0.5, 0.1});
      a.Step(Action{0.5, 0.1});
    }
    EXPECT_EQ(plain.StateHash(), a.StateHash());
  }
  // Only the two 3-cycles, each drawn about half the time.
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen.count({1, 2, 0}) + seen.count({2, 0, 1}), 2u);
  EXPECT_GE(seen.begin()->second, 15);
  EXPECT_GE(seen.rbegin()->second, 15);
}

}  // namespace
}  // namespace navsafe
