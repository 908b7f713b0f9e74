#include "navsafe/common/scenario.h"

#include <gtest/gtest.h>

#include <set>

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
        BadScenario{"{" + std::string(kRobot) + R"(, "mapYaml": "missing.yaml"})",
                    "missing.yaml"}));

}  // namespace
}  // namespace navsafe
