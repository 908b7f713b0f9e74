#include "navsafe/common/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "navsafe/common/env.h"

#include "navsafe/common/vec_env.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;
using testing::SourcePath;
using testing::WriteTemp;

TEST(SeedStreamTest, TrainingAndEvaluationNeverOverlap) {
  std::set<uint64_t> train;
  for (uint64_t base : {1ull, 2ull, 7ull}) {
    for (uint64_t i = 0; i < 20000; ++i) train.insert(EpisodeSeed(SeedStream::kTraining, base, i));
  }
  for (uint64_t base : {1ull, 2ull, 7ull}) {
    for (uint64_t i = 0; i < 20000; ++i) {
      const uint64_t e = EpisodeSeed(SeedStream::kEvaluation, base, i);
      ASSERT_EQ(train.count(e), 0u);
      ASSERT_EQ(StreamOfSeed(e), SeedStream::kEvaluation);
    }
  }
  EXPECT_EQ(StreamOfSeed(*train.begin()), SeedStream::kTraining);
  EXPECT_GT(train.size(), 59990u);  // practically no collisions inside a stream
}

TEST(ScenarioTest, RandomScenarioRespectsConstraints) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Scenario s;
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 15, seed, &s).ok());
    ASSERT_EQ(s.humans.size(), 15u);
    EXPECT_GE((s.goal - s.robot_start).Norm(), 7.0);
    for (size_t i = 0; i < s.humans.size(); ++i) {
      const auto& h = s.humans[i];
      EXPECT_EQ(h.class_index, static_cast<int>(i % 3));  // round robin
      const double zone = m->classes[h.class_index].static_zone_m;
      EXPECT_GE((h.start - s.robot_start).Norm(), 1.05 * zone);
      EXPECT_GT(h.start.x, 0);
      EXPECT_LT(h.start.x, 33.3);
      ASSERT_FALSE(h.waypoints.empty());
      EXPECT_GE((h.waypoints[0] - h.start).Norm(), 8.0 - 1e-9);
    }
  }
}

TEST(ScenarioTest, SameSeedSameScenario) {
  auto m = LoadProfile("paper");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  Scenario a, b, c;
  ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), 5, &a).ok());
  ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), 5, &b).ok());
  ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), 6, &c).ok());
  EXPECT_EQ(a.robot_start.x, b.robot_start.x);
  EXPECT_EQ(a.humans[6].start.y, b.humans[6].start.y);
  EXPECT_NE(a.robot_start.x, c.robot_start.x);
  // The paper's set: 3 adults, 2 children, 2 elders.
  int count[3] = {0, 0, 0};
  for (const auto& h : a.humans) count[h.class_index]++;
  EXPECT_EQ(count[0], 3);
  EXPECT_EQ(count[1], 2);
  EXPECT_EQ(count[2], 2);
}

TEST(ScenarioTest, HardSetDrawsClassesUniformly) {
  auto m = LoadProfile("paper");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  int count[3] = {0, 0, 0};
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Scenario s;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, HardBenchmarkSet(), seed, &s).ok());
    ASSERT_EQ(s.humans.size(), 15u);
    for (const auto& h : s.humans) count[h.class_index]++;
  }
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(count[c], 400);  // 500 expected each
    EXPECT_LT(count[c], 600);
  }
}

// world.num_static_obstacles_min: the count is drawn per seed in [min, N],
// 0 included once the field is set; unset, every episode has N.
TEST(ScenarioTest, NumStaticObstaclesMinDrawsTheCountPerSeed) {
  auto m = LoadProfile("table1");
  m->cfg.mutable_world()->set_num_static_obstacles(4);
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  const size_t arena_segments = world->segments().size();
  // Boxes are 4 segments each, circles circles.
  const auto obstacles = [&](const Scenario& s) {
    return (s.world->segments().size() - arena_segments) / 4 + s.world->circles().size();
  };
  Scenario s, again;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 5, seed, &s).ok());
    EXPECT_EQ(obstacles(s), 4u);
  }
  m->cfg.mutable_world()->set_num_static_obstacles_min(0);
  std::set<size_t> counts;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 5, seed, &s).ok());
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 5, seed, &again).ok());
    EXPECT_EQ(obstacles(s), obstacles(again));
    if (obstacles(s) == 0) {
      EXPECT_EQ(s.world.get(), world.get());  // the shared base world
    }
    EXPECT_FALSE(s.world->DiscOverlaps(s.robot_start, m->cfg.robot().radius_m()));
    counts.insert(obstacles(s));
  }
  EXPECT_EQ(counts, (std::set<size_t>{0, 1, 2, 3, 4}));
}

TEST(ScenarioTest, RandomObstaclesMakeAFreshWorld) {
  auto m = LoadProfile("paper");
  m->cfg.mutable_world()->set_num_static_obstacles(10);
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  Scenario s;
  ASSERT_TRUE(GenerateRandomScenario(*m, world, 7, 3, &s).ok());
  EXPECT_NE(s.world.get(), world.get());
  EXPECT_GT(s.world->segments().size() + s.world->circles().size(), world->segments().size());
  EXPECT_FALSE(s.world->DiscOverlaps(s.robot_start, 0.3));
}

TEST(ScenarioTest, QualitativeScenarioFilesLoad) {
  auto m = LoadProfile("table1");
  for (const char* name : {"side_3", "side_6", "side_9", "front_3", "front_6", "front_9"}) {
    Scenario s;
    Status st =
        LoadScenarioFile(*m, SourcePath(std::string("configs/scenarios/") + name + ".json"), &s);
    ASSERT_TRUE(st.ok()) << st.ToString();
    EXPECT_EQ(s.name, name);
    EXPECT_EQ(static_cast<int>(s.humans.size()), name[std::string(name).size() - 1] - '0');
    EXPECT_EQ(s.humans[0].mode, WaypointMode::kYoyo);
  }
}

struct BadScenario {
  std::string json;
  std::string expect;
};
class BadScenarioTest : public ::testing::TestWithParam<BadScenario> {};

// `n` copies of `item` as a JSON list.
std::string JsonList(const std::string& item, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? "," : "") + item;
  return s + "]";
}

TEST_P(BadScenarioTest, ClearError) {
  auto m = LoadProfile("paper");
  const std::string path = WriteTemp("bad_scenario.json", GetParam().json);
  Scenario s;
  Status st = LoadScenarioFile(*m, path, &s);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(GetParam().expect), std::string::npos) << st.message();
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
}

constexpr char kRobot[] = R"("robot": {"start": {"x": 1, "y": 1}, "goal": {"x": 9, "y": 9}})";

INSTANTIATE_TEST_SUITE_P(
    Cases, BadScenarioTest,
    ::testing::Values(
        BadScenario{"{\"robot\": {", "JSON"}, BadScenario{"{\"humans\": []}", "robot"},
        // Uncapped people and obstacles (issue 28).
        BadScenario{std::string("{") + kRobot + R"(, "humans": )" +
                        JsonList(R"({"class_name": "adult", "start": {"x": 5, "y": 5}})", 201) +
                        "}",
                    "'humans' has 201 entries: at most 200"},
        BadScenario{std::string("{") + kRobot + R"(, "obstacles": )" +
                        JsonList(R"({"x": 5, "y": 5, "size_x_m": 0.2, "size_y_m": 0.2})", 1001) +
                        "}",
                    "'obstacles' has 1001 entries: at most 1000"},
        BadScenario{R"({"robot": {"start": {"x": 1, "y": 1}}})", "robot.goal"},
        BadScenario{R"({"robot": {"start": {"x": 1, "y": 1}, "goal": {"x": "NaN", "y": 2}}})",
                    "finite"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "humans": [{"class_name": "dragon", "start": {"x": 2, "y": 2},
                        "waypoints": [{"x": 3, "y": 3}]}]})",
                    "dragon"},
        BadScenario{"{" + std::string(kRobot) + R"(, "humans": [{"class_name": "adult"}]})",
                    "humans[0].start"},
        BadScenario{"{" + std::string(kRobot) + R"(, "obstacles": [{"x": 2, "y": 2}]})",
                    "obstacles[0]"},
        BadScenario{"{" + std::string(kRobot) + R"(, "mapYaml": "missing.yaml"})", "missing.yaml"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "humans": [{"class_name": "adult", "start": {"x": 2, "y": 2},
                        "desiredSpeedMps": -0.5}]})",
                    "humans[0].desired_speed_mps"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "humans": [{"class_name": "adult", "start": {"x": 2, "y": 2},
                        "desiredSpeedMps": 40}]})",
                    "humans[0].desired_speed_mps"},
        // Geometry that makes the episode impossible.
        BadScenario{R"({"robot": {"start": {"x": 0.1, "y": 5}, "goal": {"x": 9, "y": 9}}})",
                    "'robot.start' = (0.1, 5)"},
        BadScenario{R"({"robot": {"start": {"x": -3, "y": 5}, "goal": {"x": 9, "y": 9}}})",
                    "'robot.start' = (-3, 5)"},
        BadScenario{
            "{" + std::string(kRobot) + R"(, "obstacles": [{"x": 1.2, "y": 1, "radius_m": 0.5}]})",
            "'robot.start' = (1, 1)"},
        BadScenario{R"({"robot": {"start": {"x": 1, "y": 1}, "goal": {"x": 50, "y": 9}}})",
                    "'robot.goal' = (50, 9)"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "obstacles": [{"x": 9, "y": 9, "size_x_m": 1, "size_y_m": 1}]})",
                    "'robot.goal' = (9, 9)"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "obstacles": [{"x": 5, "y": 5, "radius_m": 1}],
                        "humans": [{"class_name": "adult", "start": {"x": 5.2, "y": 5},
                        "waypoints": [{"x": 3, "y": 3}]}]})",
                    "'humans[0].start' = (5.2, 5)"},
        BadScenario{R"({"robot": {"start": {"x": 5, "y": 5}, "goal": {"x": 5.3, "y": 5}}})",
                    "within the goal radius"},
        BadScenario{"{" + std::string(kRobot) +
                        R"(, "humans": [{"class_name": "adult", "start": {"x": 1.4, "y": 1},
                        "waypoints": [{"x": 3, "y": 3}]}]})",
                    "overlaps the robot at its start"}));

TEST(ScenarioFileTest, StandingHumanNeedsNoWaypointsAndStaysPut) {
  auto m = LoadProfile("table1");
  const std::string path = WriteTemp("standing.json", "{" + std::string(kRobot) + R"(,
      "humans": [{"class_name": "adult", "start": {"x": 6, "y": 3}, "desiredSpeedMps": 0},
                 {"class_name": "adult", "start": {"x": 6, "y": 8},
                  "waypoints": [{"x": 20, "y": 8}], "desiredSpeedMps": 1.0}]})");
  auto sc = std::make_shared<Scenario>();
  Status st = LoadScenarioFile(*m, path, sc.get());
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_EQ(sc->humans.size(), 2u);
  EXPECT_DOUBLE_EQ(sc->humans[0].desired_speed_mps, 0.0);
  Env env(m);
  ASSERT_TRUE(env.Reset(sc, 3, 0).ok());
  for (int t = 0; t < 50; ++t) env.Step(Action{0.0, 0.0});
  const Human& standing = env.state().humans[0];
  EXPECT_LT((standing.pos - Vec2(6, 3)).Norm(), 1e-3);
  // The second walks at its own speed (1.0), not the adult's 0.6: 5 s ≈ 5 m
  // minus the relaxation lag.
  EXPECT_GT(env.state().humans[1].pos.x - 6.0, 0.6 * 5.0 + 0.5);
}

TEST(EncounterScenarioTest, OneStandingHumanOnThePathGeometrySharedByClass) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  const auto& gen = m->cfg.scenario();
  for (uint64_t i = 0; i < 300; ++i) {
    const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, 1, i);
    Scenario per_class[3];
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(GenerateEncounterScenario(*m, world, c, seed, &per_class[c]).ok());
    }
    const Scenario& s = per_class[0];
    ASSERT_EQ(s.humans.size(), 1u);
    EXPECT_EQ(s.humans[0].class_index, 0);
    EXPECT_DOUBLE_EQ(s.humans[0].desired_speed_mps, 0.0);
    EXPECT_NEAR((s.goal - s.robot_start).Norm(), gen.encounter_start_goal_m(), 1e-9);
    // Start and goal inside the arena, clear of the walls.
    for (const Vec2& p : {s.robot_start, s.goal}) {
      EXPECT_GT(p.x, 1.0);
      EXPECT_LT(p.x, 33.3 - 1.0);
      EXPECT_GT(p.y, 1.0);
      EXPECT_LT(p.y, 26.05 - 1.0);
    }
    // The human stands near the middle of the segment, within the lateral band.
    const Vec2 d = (s.goal - s.robot_start) * (1.0 / gen.encounter_start_goal_m());
    const Vec2 rel = s.humans[0].start - s.robot_start;
    const double along = rel.x * d.x + rel.y * d.y;
    const double side = -rel.x * d.y + rel.y * d.x;
    EXPECT_GE(along, gen.encounter_start_goal_m() * (0.5 - gen.encounter_along_jitter()) - 1e-9);
    EXPECT_LE(along, gen.encounter_start_goal_m() * (0.5 + gen.encounter_along_jitter()) + 1e-9);
    EXPECT_LE(std::fabs(side), gen.encounter_lateral_max_m() + 1e-9);
    // Paired: only the class differs.
    for (int c = 1; c < 3; ++c) {
      EXPECT_EQ(per_class[c].humans[0].class_index, c);
      EXPECT_EQ(per_class[c].robot_start.x, s.robot_start.x);
      EXPECT_EQ(per_class[c].goal.y, s.goal.y);
      EXPECT_EQ(per_class[c].robot_heading_rad, s.robot_heading_rad);
      EXPECT_EQ(per_class[c].humans[0].start.x, s.humans[0].start.x);
    }
  }
  Scenario bad;
  EXPECT_FALSE(GenerateEncounterScenario(*m, world, 3, 1, &bad).ok());
}

TEST(EncounterScenarioTest, GapFormPutsTwoPeopleSideBySideAcrossThePath) {
  auto m = LoadProfile("table1");
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  const auto& gen = m->cfg.scenario();
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Scenario ae, ea;
    ASSERT_TRUE(GenerateEncounterScenario(*m, world, std::vector<int>{0, 2}, seed, &ae).ok());
    ASSERT_TRUE(GenerateEncounterScenario(*m, world, std::vector<int>{2, 0}, seed, &ea).ok());
    ASSERT_EQ(ae.humans.size(), 2u);
    EXPECT_EQ(ae.humans[0].class_index, 0);
    EXPECT_EQ(ae.humans[1].class_index, 2);
    // Same places, classes swapped: the side a class stands on is balanced.
    EXPECT_EQ(ea.humans[0].start.x, ae.humans[0].start.x);
    EXPECT_EQ(ea.humans[0].class_index, 2);
    const Vec2 d = (ae.goal - ae.robot_start) * (1.0 / gen.encounter_start_goal_m());
    const Vec2 a = ae.humans[0].start - ae.robot_start, b = ae.humans[1].start - ae.robot_start;
    const double spacing = (ae.humans[0].start - ae.humans[1].start).Norm();
    EXPECT_GE(spacing, gen.encounter_gap_min_m() - 1e-9);
    EXPECT_LE(spacing, gen.encounter_gap_max_m() + 1e-9);
    // Left and right of the path, the gap centred on it.
    const double side_a = -a.x * d.y + a.y * d.x, side_b = -b.x * d.y + b.y * d.x;
    EXPECT_NEAR(side_a, -side_b, 1e-9);
    EXPECT_GT(side_a, 0.0);
    EXPECT_NEAR(a.x * d.x + a.y * d.y, b.x * d.x + b.y * d.y, 1e-9);
    EXPECT_EQ(ae.humans[1].desired_speed_mps, 0.0);
  }
  Scenario bad;
  EXPECT_FALSE(GenerateEncounterScenario(*m, world, std::vector<int>{}, 1, &bad).ok());
  EXPECT_FALSE(GenerateEncounterScenario(*m, world, std::vector<int>{0, 1, 2, 0}, 1, &bad).ok());
}

TEST(ScenarioTest, StandingFractionInTrainingOnly) {
  auto m = LoadProfile("table1");
  m->cfg.mutable_scenario()->set_standing_fraction(0.5);
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  int standing = 0, total = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Scenario s;
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 10, seed, &s).ok());
    for (const auto& h : s.humans) {
      ++total;
      if (h.desired_speed_mps == 0.0) {
        ++standing;
        ASSERT_EQ(h.waypoints.size(), 1u);
        EXPECT_EQ(h.waypoints[0].x, h.start.x);
      } else {
        EXPECT_LT(h.desired_speed_mps, 0.0);  // the class's
      }
    }
    // The benchmark set ignores it: same episodes as without the option.
    Scenario b, plain;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), seed, &b).ok());
    auto m0 = LoadProfile("table1");
    ASSERT_TRUE(GenerateBenchmarkScenario(*m0, world, PaperBenchmarkSet(), seed, &plain).ok());
    ASSERT_EQ(b.humans.size(), plain.humans.size());
    for (size_t i = 0; i < b.humans.size(); ++i) {
      EXPECT_LT(b.humans[i].desired_speed_mps, 0.0);
      EXPECT_EQ(b.humans[i].start.x, plain.humans[i].start.x);
    }
  }
  EXPECT_GT(standing, total * 4 / 10);
  EXPECT_LT(standing, total * 6 / 10);
}

TEST(ScenarioTest, NumHumansMinDrawsTheCountPerSeed) {
  std::shared_ptr<const StaticWorld> world;
  auto m = LoadProfile("table1");
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  Scenario s, again;
  for (uint64_t seed = 0; seed < 20; ++seed) {  // off: always the count asked for
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 9, seed, &s).ok());
    EXPECT_EQ(s.humans.size(), 9u);
  }
  m->cfg.mutable_scenario()->set_num_humans_min(2);
  std::set<size_t> counts;
  for (uint64_t seed = 0; seed < 300; ++seed) {
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 9, seed, &s).ok());
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 9, seed, &again).ok());
    EXPECT_EQ(s.humans.size(), again.humans.size());  // deterministic in the seed
    EXPECT_GE(s.humans.size(), 2u);
    EXPECT_LE(s.humans.size(), 9u);
    counts.insert(s.humans.size());
  }
  EXPECT_EQ(counts.size(), 8u);  // every count of [2, 9] drawn
  ASSERT_TRUE(GenerateRandomScenario(*m, world, 1, 5, &s).ok());
  EXPECT_EQ(s.humans.size(), 1u);  // a stage below the minimum keeps its count
}

// empty_fraction: about that share of the seeds play with nobody, the same
// seeds every time; the others keep the count they had, and with the
// option off nothing changes.
TEST(ScenarioTest, EmptyFractionEmptiesThatShareOfTheEpisodes) {
  std::shared_ptr<const StaticWorld> world;
  auto m = LoadProfile("table1");
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  auto with = LoadProfile("table1");
  with->cfg.mutable_scenario()->set_empty_fraction(0.25);
  int empty = 0;
  const int seeds = 400;
  for (uint64_t seed = 0; seed < seeds; ++seed) {
    Scenario off, on, again;
    ASSERT_TRUE(GenerateRandomScenario(*m, world, 7, seed, &off).ok());
    ASSERT_TRUE(GenerateRandomScenario(*with, world, 7, seed, &on).ok());
    ASSERT_TRUE(GenerateRandomScenario(*with, world, 7, seed, &again).ok());
    EXPECT_EQ(off.humans.size(), 7u);
    EXPECT_EQ(on.humans.size(), again.humans.size());
    EXPECT_EQ(on.robot_start.x, off.robot_start.x);  // the robot's task is the seed's
    EXPECT_EQ(on.goal.y, off.goal.y);
    if (on.humans.empty()) {
      ++empty;
    } else {
      ASSERT_EQ(on.humans.size(), off.humans.size());
      EXPECT_EQ(on.humans[3].start.x, off.humans[3].start.x);
    }
  }
  EXPECT_GT(empty, seeds * 18 / 100);
  EXPECT_LT(empty, seeds * 32 / 100);
  Model built;
  Status st = BuildModel(with->cfg, "test", &built);
  EXPECT_TRUE(st.ok()) << st.ToString();
  with->cfg.mutable_scenario()->set_empty_fraction(1.5);
  st = BuildModel(with->cfg, "test", &built);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("scenario.empty_fraction"), std::string::npos) << st.ToString();
}

// Standing humans placed in the robot's way (standing_on_path_fraction):
// on the start–goal segment at 30–70 % of its length, within 0.5 m of it,
// clear of the start by the spawn clearance; with the option off, random
// spawns almost never are.
TEST(ScenarioTest, StandingOnPathPutsStandingHumansInTheRobotsWay) {
  std::shared_ptr<const StaticWorld> world;
  int on_path[2] = {0, 0}, total[2] = {0, 0};
  for (int opt = 0; opt < 2; ++opt) {
    auto m = LoadProfile("table1");
    m->cfg.mutable_scenario()->set_standing_fraction(1.0);
    m->cfg.mutable_scenario()->set_standing_on_path_fraction(opt == 1 ? 1.0 : 0.0);
    ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
    for (uint64_t seed = 0; seed < 60; ++seed) {
      Scenario s;
      ASSERT_TRUE(GenerateRandomScenario(*m, world, 3, seed, &s).ok());
      const Vec2 d = s.goal - s.robot_start;
      const double len = d.Norm();
      const Vec2 dir = d * (1.0 / len);
      for (const auto& h : s.humans) {
        ++total[opt];
        ASSERT_EQ(h.desired_speed_mps, 0.0);
        ASSERT_EQ(h.waypoints.size(), 1u);
        EXPECT_EQ(h.waypoints[0].x, h.start.x);  // stands where it was put
        const Vec2 r = h.start - s.robot_start;
        const double along = r.x * dir.x + r.y * dir.y;
        const double lateral = std::abs(r.x * dir.y - r.y * dir.x);
        const PedClass& c = m->classes[h.class_index];
        EXPECT_GE(r.Norm(), m->cfg.scenario().spawn_clearance_factor() * c.static_zone_m +
                                m->cfg.robot().radius_m() - 1e-9);
        if (along >= 0.3 * len - 1e-9 && along <= 0.7 * len + 1e-9 && lateral <= 0.5 + 1e-9)
          ++on_path[opt];
      }
    }
  }
  EXPECT_GT(on_path[1], total[1] * 8 / 10) << on_path[1] << " of " << total[1];
  EXPECT_LT(on_path[0], total[0] / 10) << on_path[0] << " of " << total[0];
}

// The robot's start–goal segment as a frame: how far along it a point
// lies, and how far to its left.
struct PathFrame {
  explicit PathFrame(const Scenario& s)
      : start(s.robot_start), len((s.goal - s.robot_start).Norm()) {
    dir = (s.goal - s.robot_start) * (1.0 / len);
    left = Vec2(-dir.y, dir.x);
  }
  double Along(const Vec2& q) const { return (q - start).Dot(dir); }
  double Lateral(const Vec2& q) const { return (q - start).Dot(left); }
  Vec2 start, dir, left;
  double len;
};

// One seed's random scenario with an option (`m`, twice: it must be
// deterministic) and without it (`plain`), the same people in both.
void GenerateWithAndWithout(const Model& m, const Model& plain,
                            const std::shared_ptr<const StaticWorld>& world, uint64_t seed,
                            Scenario* s, Scenario* p) {
  Scenario again;
  ASSERT_TRUE(GenerateRandomScenario(m, world, 7, seed, s).ok());
  ASSERT_TRUE(GenerateRandomScenario(m, world, 7, seed, &again).ok());
  ASSERT_TRUE(GenerateRandomScenario(plain, world, 7, seed, p).ok());
  ASSERT_EQ(s->humans.size(), p->humans.size());
  for (size_t i = 0; i < s->humans.size(); ++i) {
    EXPECT_EQ(s->humans[i].start.x, again.humans[i].start.x);  // deterministic in the seed
    EXPECT_EQ(s->humans[i].class_index, p->humans[i].class_index);
  }
}

// The benchmark set ignores the training options of `m`: its scenarios are
// those of `plain`, person for person.
void ExpectBenchmarkIgnoresTheOption(const Model& m, const Model& plain,
                                     const std::shared_ptr<const StaticWorld>& world) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Scenario b, pb;
    ASSERT_TRUE(GenerateBenchmarkScenario(m, world, PaperBenchmarkSet(), seed, &b).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(plain, world, PaperBenchmarkSet(), seed, &pb).ok());
    ASSERT_EQ(b.humans.size(), pb.humans.size());
    for (size_t i = 0; i < b.humans.size(); ++i) {
      EXPECT_EQ(b.humans[i].start.x, pb.humans[i].start.x);
      EXPECT_EQ(b.humans[i].start.y, pb.humans[i].start.y);
      EXPECT_EQ(b.humans[i].waypoints.size(), pb.humans[i].waypoints.size());
      EXPECT_EQ(b.humans[i].desired_speed_mps, pb.humans[i].desired_speed_mps);
    }
  }
}

// standing_pair_fraction: in that share of episodes exactly two people of
// different classes stand across the start–goal segment, on opposite sides
// of it, their spacing in the configured range and every spot clear of the
// start and the other humans; the rest of the scenario is as without the
// option, and the benchmark set ignores it.
TEST(ScenarioTest, StandingPairStandsTwoClassesAcrossThePath) {
  std::shared_ptr<const StaticWorld> world;
  auto plain = LoadProfile("table1");
  auto m = LoadProfile("table1");
  auto* g = m->cfg.mutable_scenario();
  g->set_standing_pair_fraction(0.5);
  g->set_standing_pair_gap_min_m(2.5);
  g->set_standing_pair_gap_max_m(3.5);
  g->set_standing_pair_lateral_max_m(0.3);
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  int pairs = 0;
  const int kSeeds = 200;
  for (uint64_t seed = 0; seed < kSeeds; ++seed) {
    Scenario s, p;
    GenerateWithAndWithout(*m, *plain, world, seed, &s, &p);
    if (HasFatalFailure()) return;
    std::vector<size_t> moved;
    for (size_t i = 0; i < s.humans.size(); ++i) {
      if (s.humans[i].start.x != p.humans[i].start.x || s.humans[i].start.y != p.humans[i].start.y)
        moved.push_back(i);
    }
    if (moved.empty()) continue;
    ASSERT_EQ(moved.size(), 2u) << "seed " << seed;
    ++pairs;
    const HumanSpec &a = s.humans[moved[0]], &b = s.humans[moved[1]];
    EXPECT_NE(a.class_index, b.class_index);
    const PathFrame f(s);
    const double len = f.len;
    const auto along = [&](const Vec2& q) { return f.Along(q); };
    const auto lateral = [&](const Vec2& q) { return f.Lateral(q); };
    for (const HumanSpec* h : {&a, &b}) {
      EXPECT_EQ(h->desired_speed_mps, 0.0);
      ASSERT_EQ(h->waypoints.size(), 1u);
      EXPECT_EQ(h->waypoints[0].x, h->start.x);
      EXPECT_GE(along(h->start), 0.3 * len - 1e-9);
      EXPECT_LE(along(h->start), 0.7 * len + 1e-9);
      const PedClass& c = m->classes[h->class_index];
      EXPECT_GE((h->start - s.robot_start).Norm(),
                g->spawn_clearance_factor() * c.static_zone_m + m->cfg.robot().radius_m() - 1e-9);
      for (size_t k = 0; k < s.humans.size(); ++k) {
        if (&s.humans[k] == h) continue;
        EXPECT_GT((h->start - s.humans[k].start).Norm(),
                  c.radius_m + m->classes[s.humans[k].class_index].radius_m);
      }
    }
    EXPECT_NEAR(along(a.start), along(b.start), 1e-9);    // side by side across the path
    EXPECT_LT(lateral(a.start) * lateral(b.start), 0.0);  // one on each side
    const double spacing = (a.start - b.start).Norm();
    EXPECT_GE(spacing, 2.5 - 1e-9);
    EXPECT_LE(spacing, 3.5 + 1e-9);
    EXPECT_LE(std::abs(0.5 * (lateral(a.start) + lateral(b.start))), 0.3 + 1e-9);
  }
  EXPECT_GT(pairs, kSeeds * 3 / 10);
  EXPECT_LT(pairs, kSeeds * 6 / 10);
  ExpectBenchmarkIgnoresTheOption(*m, *plain, world);
}

// crossing_fraction: a walker so chosen starts to one side of the robot's
// start–goal segment and walks first to a waypoint on the other side,
// crossing the segment at 30–70 % of its length (±0.5 m), then along the
// random waypoints it had; the others are as without the option. Timed to
// meet the robot: a robot driving straight at its top speed passes such a
// walker (walking straight, at its class's speed) far closer than the
// walkers without the option. The share holds, standing people never
// cross, the benchmark set ignores it and the validator bounds it.
TEST(ScenarioTest, CrossingSendsWalkersAcrossTheRobotsPath) {
  std::shared_ptr<const StaticWorld> world;
  auto plain = LoadProfile("table1");
  ASSERT_TRUE(BuildConfigWorld(*plain, &world).ok());
  const double v_robot = plain->cfg.robot().v_max_mps();
  // Closest approach of a robot driving start → goal at v_robot and a
  // person walking from `a` towards `b` at `v`, over the robot's drive.
  const auto closest = [&](const Scenario& s, const Vec2& a, const Vec2& b, double v) {
    const Vec2 d = s.goal - s.robot_start;
    const double len = d.Norm(), seg = (b - a).Norm();
    double best = 1e9;
    for (double t = 0; t <= len / v_robot; t += 0.05) {
      const Vec2 r = s.robot_start + d * (t * v_robot / len);
      const Vec2 h = a + (b - a) * (std::min(t * v, seg) / seg);
      best = std::min(best, (r - h).Norm());
    }
    return best;
  };
  for (const double share : {1.0, 0.5}) {
    auto m = LoadProfile("table1");
    m->cfg.mutable_scenario()->set_crossing_fraction(share);
    m->cfg.mutable_scenario()->set_standing_fraction(0.2);
    plain->cfg.mutable_scenario()->set_standing_fraction(0.2);
    int walkers = 0, crossers = 0;
    double near_cross = 0, near_plain = 0;
    const int kSeeds = 100;
    for (uint64_t seed = 0; seed < kSeeds; ++seed) {
      Scenario s, p;
      GenerateWithAndWithout(*m, *plain, world, seed, &s, &p);
      if (HasFatalFailure()) return;
      const PathFrame f(s);
      const double len = f.len;
      const auto along = [&](const Vec2& q) { return f.Along(q); };
      const auto lateral = [&](const Vec2& q) { return f.Lateral(q); };
      for (size_t i = 0; i < s.humans.size(); ++i) {
        const HumanSpec &h = s.humans[i], &ph = p.humans[i];
        EXPECT_EQ(h.desired_speed_mps, ph.desired_speed_mps);
        const bool moved = h.start.x != ph.start.x || h.start.y != ph.start.y;
        if (ph.desired_speed_mps == 0.0) {
          EXPECT_FALSE(moved) << "a standing person was sent walking, seed " << seed;
          continue;
        }
        ++walkers;
        const PedClass& c = m->classes[h.class_index];
        if (!moved) {
          EXPECT_EQ(h.waypoints.size(), ph.waypoints.size());
          continue;
        }
        ++crossers;
        ASSERT_EQ(h.waypoints.size(), ph.waypoints.size() + 1);
        for (size_t k = 0; k < ph.waypoints.size(); ++k) {
          EXPECT_EQ(h.waypoints[k + 1].x, ph.waypoints[k].x);  // then its own route
        }
        const Vec2 wp = h.waypoints[0];
        ASSERT_LT(lateral(h.start) * lateral(wp), 0.0) << "seed " << seed;  // across the path
        const double t = lateral(h.start) / (lateral(h.start) - lateral(wp));
        const double at = along(h.start + (wp - h.start) * t);
        EXPECT_GE(at, 0.3 * len - 0.5 - 1e-9);
        EXPECT_LE(at, 0.7 * len + 0.5 + 1e-9);
        EXPECT_GE((h.start - s.robot_start).Norm(),
                  m->cfg.scenario().spawn_clearance_factor() * c.static_zone_m +
                      m->cfg.robot().radius_m() - 1e-9);
        EXPECT_FALSE(world->PointInsideSolid(h.start));
        EXPECT_FALSE(world->PointInsideSolid(wp));
        near_cross += closest(s, h.start, wp, c.desired_speed_mps);
        near_plain += closest(p, ph.start, ph.waypoints[0], c.desired_speed_mps);
      }
    }
    ASSERT_GT(crossers, 0);
    const double got = double(crossers) / walkers;
    EXPECT_GT(got, share * 0.75) << crossers << " of " << walkers;
    EXPECT_LE(got, std::min(1.0, share * 1.25)) << crossers << " of " << walkers;
    // Met on the way: under a metre and a half on average (0.7 m when
    // written), against about 8.6 m for the same people without the option.
    EXPECT_LT(near_cross / crossers, 1.5);
    EXPECT_GT(near_plain / crossers, 4.0 * near_cross / crossers);
    ExpectBenchmarkIgnoresTheOption(*m, *plain, world);
  }
  Model built;
  auto bad = LoadProfile("table1");
  bad->cfg.mutable_scenario()->set_crossing_fraction(1.5);
  const Status st = BuildModel(bad->cfg, "test", &built);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("scenario.crossing_fraction"), std::string::npos) << st.ToString();
}

// The crossing evaluation set: the paper set's seeds, robots, goals and
// people, with about half of the walkers crossing the robot's way first;
// whatever the config's training option says.
TEST(ScenarioTest, CrossingSetIsThePaperSetWithHalfTheWalkersCrossing) {
  std::shared_ptr<const StaticWorld> world;
  auto m = LoadProfile("paper");
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  auto trained = LoadProfile("paper");
  trained->cfg.mutable_scenario()->set_crossing_fraction(1.0);  // ignored by the sets
  const BenchmarkSet set = CrossingBenchmarkSet();
  EXPECT_EQ(set.num_humans, PaperBenchmarkSet().num_humans);
  EXPECT_EQ(set.classes_round_robin, PaperBenchmarkSet().classes_round_robin);
  int walkers = 0, crossers = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Scenario c, c2, p;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, seed, &c).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*trained, world, set, seed, &c2).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), seed, &p).ok());
    EXPECT_EQ(c.robot_start.x, p.robot_start.x);
    EXPECT_EQ(c.goal.y, p.goal.y);
    EXPECT_EQ(c.robot_heading_rad, p.robot_heading_rad);
    ASSERT_EQ(c.humans.size(), p.humans.size());
    for (size_t i = 0; i < c.humans.size(); ++i) {
      EXPECT_EQ(c.humans[i].start.x, c2.humans[i].start.x);
      EXPECT_EQ(c.humans[i].class_index, p.humans[i].class_index);
      ++walkers;
      if (c.humans[i].waypoints.size() == p.humans[i].waypoints.size() + 1) {
        ++crossers;
        EXPECT_EQ(c.humans[i].waypoints.back().x, p.humans[i].waypoints.back().x);
      } else {
        EXPECT_EQ(c.humans[i].start.x, p.humans[i].start.x);
      }
    }
  }
  EXPECT_GT(crossers, walkers * 35 / 100) << crossers << " of " << walkers;
  EXPECT_LT(crossers, walkers * 65 / 100) << crossers << " of " << walkers;
}

}  // namespace
}  // namespace navsafe
