// The dense set and the crowd suite's generators (docs/scenarios.md):
// determinism, the spawn rules every family keeps, and what makes each
// family what it is.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "navsafe/common/env.h"
#include "navsafe/common/scenario.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;

// The distance of `p` from the segment a–b and where along it (0..1) it is.
double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b, double* along = nullptr) {
  const Vec2 d = b - a;
  const double t =
      std::clamp(((p - a).x * d.x + (p - a).y * d.y) / (d.x * d.x + d.y * d.y), 0.0, 1.0);
  if (along != nullptr) *along = t;
  return (p - (a + d * t)).Norm();
}

const char* kFamilies[] = {"dense",    "circle",  "flows", "standing",
                           "corridor", "clutter", "fast",  "crowd"};

TEST(CrowdSuiteTest, EveryNameIsASetAndRoundTrips) {
  for (const char* name : kFamilies) {
    BenchmarkSet set;
    ASSERT_TRUE(BenchmarkSetByName(name, &set)) << name;
    EXPECT_STREQ(BenchmarkSetName(set.id), name);
    EXPECT_NE(set.family, SetFamily::kRandom) << name;
    EXPECT_EQ(IsSuiteSet(set), std::string(name) != "dense") << name;
  }
  BenchmarkSet set;
  EXPECT_FALSE(BenchmarkSetByName("circles", &set));
  EXPECT_NE(BenchmarkSetNames().find("corridor"), std::string::npos);
  ASSERT_TRUE(BenchmarkSetByName("circle", &set));
  EXPECT_EQ(BenchmarkSetLabel(set), "circle-10");
  set.num_humans = 20;
  EXPECT_EQ(BenchmarkSetLabel(set), "circle-20");
}

TEST(CrowdSuiteTest, SameSeedSameSceneAndSeedsDiffer) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  for (const char* name : kFamilies) {
    BenchmarkSet set;
    ASSERT_TRUE(BenchmarkSetByName(name, &set));
    Scenario a, b, c;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, 11, &a).ok()) << name;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, 11, &b).ok()) << name;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, 12, &c).ok()) << name;
    ASSERT_EQ(a.humans.size(), b.humans.size()) << name;
    EXPECT_EQ(a.robot_start.x, b.robot_start.x) << name;
    EXPECT_EQ(a.goal.y, b.goal.y) << name;
    for (size_t i = 0; i < a.humans.size(); ++i) {
      EXPECT_EQ(a.humans[i].start.x, b.humans[i].start.x) << name;
      EXPECT_EQ(a.humans[i].waypoints.size(), b.humans[i].waypoints.size()) << name;
    }
    EXPECT_NE(a.robot_start.x, c.robot_start.x) << name;
  }
}

// Every family's episodes: people spawned clear of the robot and of each
// other, inside the world and outside its solids; the robot free to start.
TEST(CrowdSuiteTest, SpawnRulesHoldInEveryFamily) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  for (const char* name : kFamilies) {
    BenchmarkSet set;
    ASSERT_TRUE(BenchmarkSetByName(name, &set));
    size_t people = 0;
    for (uint64_t seed = 0; seed < 60; ++seed) {
      Scenario s;
      ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, seed, &s).ok()) << name;
      ASSERT_TRUE(s.world);
      EXPECT_FALSE(s.world->DiscOverlaps(s.robot_start, m->cfg.robot().radius_m())) << name;
      EXPECT_FALSE(s.world->PointInsideSolid(s.goal)) << name;
      people += s.humans.size();
      for (size_t i = 0; i < s.humans.size(); ++i) {
        const HumanSpec& h = s.humans[i];
        const PedClass& cls = m->classes[h.class_index];
        EXPECT_GE((h.start - s.robot_start).Norm(),
                  1.05 * cls.static_zone_m + m->cfg.robot().radius_m() - 1e-9)
            << name << " seed " << seed;
        EXPECT_FALSE(s.world->PointInsideSolid(h.start)) << name;
        EXPECT_FALSE(h.waypoints.empty()) << name;
        for (size_t j = 0; j < i; ++j) {
          EXPECT_GT((h.start - s.humans[j].start).Norm(),
                    cls.radius_m + m->classes[s.humans[j].class_index].radius_m)
              << name << " seed " << seed;
        }
      }
    }
    EXPECT_GT(people, 60u) << name;  // more than one person an episode
  }
}

TEST(CrowdSuiteTest, DenseWalkersMeetTheRobotsWay) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  int near = 0, total = 0, near_paper = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Scenario dense, paper;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, DenseBenchmarkSet(), seed, &dense).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), seed, &paper).ok());
    ASSERT_EQ(dense.humans.size(), 7u);
    // The §8 set's robot, goal and classes; only the routes differ.
    EXPECT_EQ(dense.robot_start.x, paper.robot_start.x);
    EXPECT_EQ(dense.goal.x, paper.goal.x);
    for (size_t i = 0; i < 7; ++i) {
      EXPECT_EQ(dense.humans[i].class_index, paper.humans[i].class_index);
      ++total;
      // The first waypoint lies beyond the way: the leg from the start to
      // it crosses the segment.
      const Vec2 a = dense.humans[i].start, b = dense.humans[i].waypoints[0];
      const Vec2 d = dense.goal - dense.robot_start;
      const auto side = [&](const Vec2& p) {
        return d.x * (p - dense.robot_start).y - d.y * (p - dense.robot_start).x;
      };
      if (side(a) * side(b) < 0 &&
          SegmentDistance(dense.humans[i].start, dense.robot_start, dense.goal) < 15.0) {
        ++near;
      }
      const Vec2 pa = paper.humans[i].start, pb = paper.humans[i].waypoints[0];
      if (side(pa) * side(pb) < 0) ++near_paper;
    }
  }
  EXPECT_GT(near, total * 9 / 10);
  EXPECT_LT(near_paper, near);
}

TEST(CrowdSuiteTest, CircleHumansHeadForTheOppositePoint) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  for (int n : {5, 10, 20}) {
    BenchmarkSet set = SuiteBenchmarkSet(SetFamily::kCircle);
    set.num_humans = n;
    const auto& q = m->cfg.scenario().suite();
    const double r = n == 5    ? q.circle_radius_5_m()
                     : n == 10 ? q.circle_radius_10_m()
                               : q.circle_radius_20_m();
    size_t placed = 0;
    for (uint64_t seed = 0; seed < 30; ++seed) {
      Scenario s;
      ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, seed, &s).ok());
      const Vec2 c = (s.robot_start + s.goal) * 0.5;
      EXPECT_NEAR((s.goal - s.robot_start).Norm(), 2 * r, 1e-9);
      placed += s.humans.size();
      for (const HumanSpec& h : s.humans) {
        EXPECT_NEAR((h.start - c).Norm(), r, q.circle_jitter_m());
        // Its target: the opposite point, within the jitter.
        EXPECT_LT((h.waypoints[0] - (c - (h.start - c))).Norm(), 2.0 * q.circle_jitter_m());
      }
    }
    EXPECT_GE(placed, size_t(30 * n * 9 / 10)) << n;
  }
}

TEST(CrowdSuiteTest, StandingPeopleStandAndFlowsWalkAlongTheWay) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  BenchmarkSet standing = SuiteBenchmarkSet(SetFamily::kStanding);
  BenchmarkSet flows = SuiteBenchmarkSet(SetFamily::kFlows);
  BenchmarkSet fast = SuiteBenchmarkSet(SetFamily::kFast);
  const auto& q = m->cfg.scenario().suite();
  for (uint64_t seed = 0; seed < 40; ++seed) {
    Scenario s, f, v;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, standing, seed, &s).ok());
    for (const HumanSpec& h : s.humans) {
      EXPECT_EQ(h.desired_speed_mps, 0.0);
      EXPECT_LT(SegmentDistance(h.start, s.robot_start, s.goal), q.standing_lateral_m() + 1.0);
    }
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, flows, seed, &f).ok());
    EXPECT_GE(f.humans.size(), 2u);
    const Vec2 dir = (f.goal - f.robot_start) * (1.0 / (f.goal - f.robot_start).Norm());
    for (const HumanSpec& h : f.humans) {
      const Vec2 leg = h.waypoints[0] - h.start;
      // Along the way (head-on or overtaking), not across it.
      EXPECT_GT(std::fabs(leg.x * dir.x + leg.y * dir.y), 0.9 * leg.Norm());
      EXPECT_GT(h.desired_speed_mps, 0.0);
    }
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, fast, seed, &v).ok());
    for (const HumanSpec& h : v.humans) {
      EXPECT_GE(h.desired_speed_mps, q.fast_speed_min_mps());
      EXPECT_LE(h.desired_speed_mps, q.fast_speed_max_mps());
    }
  }
}

TEST(CrowdSuiteTest, CorridorAndClutterBuildTheirOwnGeometry) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  std::set<std::string> forms;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    Scenario c, k;
    ASSERT_TRUE(
        GenerateBenchmarkScenario(*m, world, SuiteBenchmarkSet(SetFamily::kCorridor), seed, &c)
            .ok());
    forms.insert(c.name);
    EXPECT_NE(c.world.get(), world.get());
    // The passage's middle is free of walls; its sides are not far.
    const Vec2 mid = (c.robot_start + c.goal) * 0.5;
    Vec2 away;
    const double clear = c.world->NearestObstacle(mid, &away);
    EXPECT_GE(clear, 0.5 * m->cfg.scenario().suite().corridor_width_min_m() - 0.31);
    EXPECT_LE(clear, 0.5 * m->cfg.scenario().suite().corridor_width_max_m() + 0.31);
    ASSERT_TRUE(
        GenerateBenchmarkScenario(*m, world, SuiteBenchmarkSet(SetFamily::kClutter), seed, &k)
            .ok());
    EXPECT_NE(k.world.get(), world.get());
    EXPECT_FALSE(k.world->DiscOverlaps(k.goal, m->cfg.robot().radius_m()));
  }
  EXPECT_EQ(forms, (std::set<std::string>{"corridor", "doorway"}));
}

TEST(CrowdSuiteTest, CrowdMixesEveryFamily) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  std::set<std::string> names;
  for (uint64_t seed = 0; seed < 120; ++seed) {
    Scenario s;
    ASSERT_TRUE(
        GenerateBenchmarkScenario(*m, world, SuiteBenchmarkSet(SetFamily::kCrowd), seed, &s).ok());
    names.insert(s.name == "doorway"              ? "corridor"
                 : s.name.rfind("circle", 0) == 0 ? "circle"
                                                  : s.name);
  }
  EXPECT_EQ(names,
            (std::set<std::string>{"circle", "flows", "standing", "corridor", "clutter", "fast"}));
}

TEST(CrowdSuiteTest, TrioRotatesTheLabelsOverTheSameSpots) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Scenario a, b;
    ASSERT_TRUE(GenerateEncounterScenario(*m, world, std::vector<int>{0, 1, 2}, seed, &a).ok());
    ASSERT_TRUE(GenerateEncounterScenario(*m, world, std::vector<int>{1, 2, 0}, seed, &b).ok());
    ASSERT_EQ(a.humans.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(a.humans[i].start.x, b.humans[i].start.x);
      EXPECT_EQ(a.humans[i].desired_speed_mps, 0.0);
      double along = 0;
      EXPECT_LE(SegmentDistance(a.humans[i].start, a.robot_start, a.goal, &along),
                m->cfg.scenario().suite().trio_lateral_max_m() + 1e-9);
      EXPECT_NEAR(along, 0.3 + 0.2 * i, 1e-6);
    }
    EXPECT_EQ(b.humans[0].class_index, 1);
  }
  Scenario bad;
  EXPECT_FALSE(GenerateEncounterScenario(*m, world, std::vector<int>{0, 1, 2, 0}, 1, &bad).ok());
}

TEST(CrowdSuiteTest, TrainingDrawsSuiteEpisodesOnlyWhenAsked) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  auto mix = std::make_shared<Model>();
  config::EnvConfig cfg = m->cfg;
  cfg.mutable_scenario()->set_suite_fraction(0.5);
  cfg.mutable_scenario()->add_suite_families("circle");
  cfg.mutable_scenario()->add_suite_families("standing");
  ASSERT_TRUE(BuildModel(cfg, "test", mix.get()).ok());
  int suite = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Scenario plain, mixed;
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 7, seed, &plain).ok());
    ASSERT_TRUE(GenerateRandomScenario(*mix, world, 7, seed, &mixed).ok());
    EXPECT_EQ(plain.name, "random");
    if (mixed.name != "random") {
      ++suite;
      EXPECT_TRUE(mixed.name == "standing" || mixed.name.rfind("circle", 0) == 0) << mixed.name;
    } else {
      // The episodes left to the random generator are as without the option.
      EXPECT_EQ(mixed.robot_start.x, plain.robot_start.x);
    }
  }
  EXPECT_GT(suite, 70);
  EXPECT_LT(suite, 130);
  cfg.mutable_scenario()->add_suite_families("paper");
  Model bad;
  EXPECT_FALSE(BuildModel(cfg, "test", &bad).ok());
}

// The straight-to-goal planner turns to its goal and reaches it in an
// empty arena.
TEST(CrowdSuiteTest, StraightToGoalReachesAnOpenGoal) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  auto s = std::make_shared<Scenario>();
  ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), 3, s.get()).ok());
  s->humans.clear();
  Env env(m);
  ASSERT_TRUE(env.Reset(s, 3, 0).ok());
  StepInfo info;
  do {
    info = env.Step(StraightToGoalAction(env));
  } while (!info.done);
  EXPECT_EQ(info.outcome, Outcome::kSuccess);
}

}  // namespace
}  // namespace navsafe
