#include <gtest/gtest.h>

#include <filesystem>

#include "navsafe/common/file_io.h"
#include "navsafe/common/model.h"
#include "navsafe/common/scenario.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;
using testing::WriteTemp;

TEST(ConfigTest, RewardZoneIsValidatedAndClearedForTheBenchmark) {
  auto base = LoadProfile("paper");
  config::EnvConfig cfg = base->cfg;
  cfg.mutable_pedestrians()->mutable_classes(1)->set_reward_zone_m(-1.0);
  Model m;
  const Status st = BuildModel(cfg, "bad", &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("reward_zone_m"), std::string::npos) << st.message();
  cfg.mutable_pedestrians()->mutable_classes(1)->set_reward_zone_m(2.5);
  const config::EnvConfig bench = BenchmarkEnvOf(cfg);
  for (const auto& k : bench.pedestrians().classes()) EXPECT_FALSE(k.has_reward_zone_m());
}

TEST(ConfigTest, ProfilesLoadWithSpecValues) {
  auto paper = LoadProfile("paper");
  EXPECT_DOUBLE_EQ(paper->cfg.robot().v_max_mps(), 0.6);
  EXPECT_DOUBLE_EQ(paper->cfg.robot().collision_distance_m(), 0.3);
  EXPECT_DOUBLE_EQ(paper->cfg.reward().near_obstacle_penalty(), 0.0);
  auto t1 = LoadProfile("table1");
  EXPECT_DOUBLE_EQ(t1->cfg.robot().v_max_mps(), 1.2);
  EXPECT_DOUBLE_EQ(t1->cfg.robot().collision_distance_m(), 0.315);
  EXPECT_DOUBLE_EQ(t1->cfg.eval_goal_radius_m(), 0.6);
  EXPECT_DOUBLE_EQ(t1->cfg.reward().near_obstacle_penalty(), -0.15);
  ASSERT_EQ(t1->classes.size(), 3u);
  EXPECT_EQ(t1->classes[2].name, "elder");
  EXPECT_DOUBLE_EQ(t1->classes[2].static_zone_m, 1.5);
  EXPECT_DOUBLE_EQ(t1->classes[1].desired_speed_mps, 0.4);
  EXPECT_DOUBLE_EQ(t1->classes[0].radius_m, 0.32);
}

TEST(ConfigTest, DefaultsEqualSpec) {
  config::EnvConfig c;  // everything default, classes filled by BuildModel
  Model m;
  ASSERT_TRUE(BuildModel(c, "<inline>", &m).ok());
  EXPECT_DOUBLE_EQ(m.cfg.world().dt_s(), 0.1);
  EXPECT_EQ(m.cfg.world().max_steps(), 512);
  EXPECT_DOUBLE_EQ(m.cfg.world().arena_width_m(), 33.3);
  EXPECT_EQ(m.cfg.lidar().num_beams(), 360);
  EXPECT_DOUBLE_EQ(m.cfg.lidar().range_max_m(), 8.0);
  EXPECT_DOUBLE_EQ(m.cfg.pedestrians().social_force().relaxation_time_s(), 0.5);
  EXPECT_DOUBLE_EQ(m.cfg.pedestrians().social_force().weight_social(), 2.1);
  EXPECT_DOUBLE_EQ(m.cfg.pedestrians().social_force().obstacle_sigma_m(), 0.8);
  EXPECT_FALSE(m.cfg.pedestrians().social_force().robot_visible_to_pedestrians());
  EXPECT_DOUBLE_EQ(m.cfg.zones().k_v(), 1.5);
  EXPECT_DOUBLE_EQ(m.cfg.reward().k_sz(), -0.08);
  EXPECT_DOUBLE_EQ(m.cfg.reward().progress_negative(), -0.14);
  EXPECT_EQ(m.cfg.observation().max_humans(), 21);
  EXPECT_EQ(m.classes.size(), 3u);
  ASSERT_EQ(m.cfg.curriculum().stage_humans_size(), 7);
  EXPECT_EQ(m.cfg.curriculum().stage_humans(6), 15);
}

TEST(ConfigTest, FourthClassByConfigAlone) {
  const std::string path = WriteTemp("four.pbtxt", R"(
pedestrians {
  classes { name: "adult" id: 0 desired_speed_mps: 0.6 radius_m: 0.32 static_zone_m: 1.0 }
  classes { name: "child" id: 1 desired_speed_mps: 0.4 radius_m: 0.25 static_zone_m: 1.2 }
  classes { name: "elder" id: 2 desired_speed_mps: 0.1 radius_m: 0.30 static_zone_m: 1.5 }
  classes { name: "forklift" id: 3 desired_speed_mps: 1.0 radius_m: 0.6 static_zone_m: 2.5 }
})");
  Model m;
  ASSERT_TRUE(LoadModel(path, &m).ok());
  EXPECT_EQ(m.ClassIndex("forklift"), 3);
  EXPECT_DOUBLE_EQ(m.classes[3].static_zone_m, 2.5);
}

TEST(ConfigTest, JsonConfigLoads) {
  const std::string path = WriteTemp(
      "c.json", R"({"profile": "x", "robot": {"vMaxMps": 0.9}, "world": {"maxSteps": 100}})");
  Model m;
  Status st = LoadModel(path, &m);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_DOUBLE_EQ(m.cfg.robot().v_max_mps(), 0.9);
  EXPECT_EQ(m.cfg.world().max_steps(), 100);
}

struct BadCase {
  const char* text;
  const char* expect_in_message;
};

class BadConfigTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadConfigTest, ErrorNamesFileFieldAndValue) {
  const std::string path = WriteTemp("bad.pbtxt", GetParam().text);
  Model m;
  Status st = LoadModel(path, &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
  EXPECT_NE(st.message().find(GetParam().expect_in_message), std::string::npos) << st.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadConfigTest,
    ::testing::Values(
        BadCase{"robot { v_max_mps: -1 }", "robot.v_max_mps' = -1"},
        BadCase{"world { dt_s: nan }", "world.dt_s"},
        BadCase{"lidar { num_beams: 0 }", "lidar.num_beams' = 0"},
        BadCase{"robot { radius_m: 0.3 ", "line"}, BadCase{"no_such_field: 3", "no_such_field"},
        BadCase{"pedestrians { classes { name: \"a\" id: 9 desired_speed_mps: 1 "
                "radius_m: 0.3 static_zone_m: 1 } }",
                "classes[0].id' = 9"},
        BadCase{"pedestrians { classes { name: \"a\" id: 0 radius_m: 0.3 "
                "static_zone_m: 1 } }",
                "desired_speed_mps"},
        BadCase{"lidar { dropout_prob: 1.5 }", "dropout_prob' = 1.5"},
        BadCase{"scenario { standing_pair_fraction: -0.1 }", "standing_pair_fraction' = -0.1"},
        BadCase{"scenario { standing_pair_gap_min_m: 3 standing_pair_gap_max_m: 2 }",
                "standing_pair_gap_max_m' = 2"},
        BadCase{"robot { v_max_mps: 1e300 }", "robot.v_max_mps' = 1e+300"},
        BadCase{"reward { arrival: 1e308 }", "reward.arrival' = 1e+308"},
        BadCase{"scenario { wall_margin_m: -1 }", "scenario.wall_margin_m' = -1"},
        BadCase{"pedestrians { social_force { n: -2 } }", "pedestrians.social_force.n' = -2"},
        BadCase{"pedestrians { random_waypoint_count: 100000000 }",
                "random_waypoint_count' = 1e+08: must be in [1, 1024]"},
        // Physical magnitudes are bounded (issue 28): a class speed of 1e300
        // used to be accepted.
        BadCase{"pedestrians { classes { name: \"a\" id: 0 desired_speed_mps: 1e300 "
                "radius_m: 0.3 static_zone_m: 1 } }",
                "classes[0].desired_speed_mps' = 1e+300"},
        BadCase{"pedestrians { classes { name: \"a\" id: 0 desired_speed_mps: 50 "
                "radius_m: 0.3 static_zone_m: 1 } }",
                "classes[0].desired_speed_mps' = 50: must be <= 10"},
        BadCase{"lidar { range_max_m: 5000 }", "lidar.range_max_m' = 5000"},
        BadCase{"zones { k_v: 1e9 }", "zones.k_v' = 1e+09"},
        BadCase{"world { max_steps: 2000000000 }", "world.max_steps' = 2e+09"},
        BadCase{"pedestrians { social_force { max_speed_factor: 1e5 } }",
                "max_speed_factor' = 100000"}));

// An empty file (blanks and comments only) used to load as every default,
// i.e. silently as the paper profile.
TEST(ConfigTest, AnEmptyConfigIsRefused) {
  for (const char* text : {"", "\n  \n", "# nothing but a comment\n\n# and another\n"}) {
    const std::string path = WriteTemp("empty_cfg.pbtxt", text);
    Model m;
    const Status st = LoadModel(path, &m);
    ASSERT_FALSE(st.ok()) << "'" << text << "'";
    EXPECT_NE(st.message().find("empty"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
  }
  const std::string ok = WriteTemp("profile_only.pbtxt", "profile: \"paper\"\n");
  Model m;
  EXPECT_TRUE(LoadModel(ok, &m).ok());
}

TEST(ConfigTest, MissingFileIsNotFound) {
  Model m;
  Status st = LoadModel("/nonexistent/navsafe.pbtxt", &m);
  EXPECT_EQ(st.code(), Status::kNotFound);
  EXPECT_NE(st.message().find("/nonexistent/navsafe.pbtxt"), std::string::npos);
}

// A path that is not a regular file is refused by name: a directory would
// read as an empty file (every default), a device like /dev/zero forever.
TEST(ConfigTest, DirectoryOrDeviceIsRefusedNotReadAsDefaults) {
  Model m;
  const std::string dir = ::testing::TempDir();
  Status st = LoadModel(dir, &m);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("is a directory"), std::string::npos) << st.message();
  st = LoadModel("/dev/zero", &m);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("not a regular file"), std::string::npos) << st.message();
  // As an overlay after a good profile, too.
  st = LoadModel(testing::SourcePath("configs/profiles/table1.pbtxt") + ",/dev/zero", &m);
  EXPECT_EQ(st.code(), Status::kInvalidArgument) << st.message();
}

TEST(FileIoTest, ReadWholeFileLimitsAndKinds) {
  const std::string path = WriteTemp("whole.txt", "0123456789");
  std::string out;
  ASSERT_TRUE(ReadWholeFile(path, "thing", 10, &out).ok());
  EXPECT_EQ(out, "0123456789");
  Status st = ReadWholeFile(path, "thing", 9, &out);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("larger than 9"), std::string::npos) << st.message();
  EXPECT_TRUE(out.empty());
  st = ReadWholeFile("/nonexistent/x", "thing", 10, &out);
  EXPECT_EQ(st.code(), Status::kNotFound);
  EXPECT_NE(st.message().find("cannot open thing"), std::string::npos) << st.message();
  EXPECT_EQ(ReadWholeFile("/dev/null", "thing", 10, &out).code(), Status::kInvalidArgument);
  const std::string empty = WriteTemp("empty.txt", "");
  ASSERT_TRUE(ReadWholeFile(empty, "thing", 10, &out).ok());
  EXPECT_TRUE(out.empty());
}

// Every file in configs/training/ is an overlay that loads on both
// profiles, validates, and changes the config it lies on.
TEST(ConfigOverlayTest, EveryShippedTrainingOverlayLoadsOnBothProfiles) {
  const std::string dir = testing::SourcePath("configs/training");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".pbtxt") continue;
    ++files;
    // It loads on both profiles and changes at least one (raw_base_only
    // turns off table1's near-obstacle term, which paper does not have).
    int changed = 0;
    for (const char* profile : {"table1", "paper"}) {
      const std::string base =
          testing::SourcePath(std::string("configs/profiles/") + profile + ".pbtxt");
      Model plain, overlaid;
      ASSERT_TRUE(LoadModel(base, &plain).ok());
      const Status st = LoadModel(base + "," + e.path().string(), &overlaid);
      ASSERT_TRUE(st.ok()) << e.path() << ": " << st.ToString();
      if (plain.cfg.SerializeAsString() != overlaid.cfg.SerializeAsString()) ++changed;
    }
    EXPECT_GE(changed, 1) << e.path() << " changes neither profile";
  }
  EXPECT_GE(files, 6);  // semantic, standing_on_path, varied_crowds, step_cost, pairs, obstacles
}

// A relative map_yaml is resolved against the folder of the file that
// names it, also when that file is an overlay in a list whose other files
// lie elsewhere (configs/eval/room_map.pbtxt on a profile).
TEST(ConfigOverlayTest, RelativeMapPathIsResolvedAgainstItsOwnFile) {
  const std::string stack = testing::SourcePath("configs/profiles/table1.pbtxt") + "," +
                            testing::SourcePath("configs/eval/room_map.pbtxt");
  config::EnvConfig cfg;
  ASSERT_TRUE(LoadEnvConfig(stack, &cfg).ok());
  EXPECT_EQ(cfg.world().map_yaml(),
            testing::SourcePath("configs/eval") + "/../maps/room_blocks.yaml");
  Model m;
  const Status st = LoadModel(stack, &m);
  ASSERT_TRUE(st.ok()) << st.ToString();
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(m, &world).ok());
  EXPECT_GT(world->segments().size(), 4u);  // the room's walls, partition and blocks
  // The other way round: the overlay's own folder, not the profile's.
  const std::string moved =
      testing::WriteTemp("room_overlay.pbtxt", "world { map_yaml: \"room_blocks.yaml\" }");
  ASSERT_TRUE(
      LoadModel(testing::SourcePath("configs/profiles/table1.pbtxt") + "," + moved, &m).ok());
  EXPECT_EQ(m.cfg.world().map_yaml(),
            moved.substr(0, moved.find_last_of('/')) + "/room_blocks.yaml");
  const Status missing = BuildConfigWorld(m, &world);  // no such map beside the overlay
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("room_blocks.yaml"), std::string::npos) << missing.ToString();
}

// A checkpoint trained among random obstacles is benchmarked in the empty
// arena: BenchmarkEnvOf drops them, and the rest of the config stays.
TEST(ConfigOverlayTest, BenchmarkEnvOfDropsTrainingObstacles) {
  Model trained;
  ASSERT_TRUE(LoadModel(testing::SourcePath("configs/profiles/table1.pbtxt") + "," +
                            testing::SourcePath("configs/training/obstacles.pbtxt"),
                        &trained)
                  .ok());
  ASSERT_EQ(trained.cfg.world().num_static_obstacles(), 10);
  auto bench = std::make_shared<Model>();
  ASSERT_TRUE(BuildModel(BenchmarkEnvOf(trained.cfg), "bench", bench.get()).ok());
  EXPECT_EQ(bench->cfg.world().num_static_obstacles(), 0);
  EXPECT_FALSE(bench->cfg.world().has_num_static_obstacles_min());
  EXPECT_EQ(bench->cfg.world().obstacle_max_size_m(), 4.0);  // the rest as trained
  std::shared_ptr<const StaticWorld> world;
  ASSERT_TRUE(BuildConfigWorld(*bench, &world).ok());
  int with_obstacles[2] = {0, 0};
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Scenario a, b;
    ASSERT_TRUE(GenerateBenchmarkScenario(trained, world, PaperBenchmarkSet(), seed, &a).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*bench, world, PaperBenchmarkSet(), seed, &b).ok());
    with_obstacles[0] += a.world.get() != world.get();
    with_obstacles[1] += b.world.get() != world.get();
  }
  EXPECT_GT(with_obstacles[0], 10);  // the training config would have put obstacles in
  EXPECT_EQ(with_obstacles[1], 0);

  // A training overlay that lengthens the routes or jitters the speeds does
  // not change the benchmark's episodes.
  config::EnvConfig longer = trained.cfg;
  longer.mutable_world()->clear_num_static_obstacles();
  longer.mutable_scenario()->set_min_start_goal_m(14.0);
  longer.mutable_scenario()->set_wall_margin_m(2.0);
  longer.mutable_pedestrians()->mutable_social_force()->set_speed_jitter_std_mps(0.2);
  auto plain = std::make_shared<Model>(), pinned = std::make_shared<Model>();
  config::EnvConfig plain_cfg = trained.cfg;
  plain_cfg.mutable_world()->clear_num_static_obstacles();
  ASSERT_TRUE(BuildModel(BenchmarkEnvOf(plain_cfg), "plain", plain.get()).ok());
  ASSERT_TRUE(BuildModel(BenchmarkEnvOf(longer), "pinned", pinned.get()).ok());
  EXPECT_EQ(pinned->cfg.scenario().min_start_goal_m(), 7.0);
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Scenario a, b;
    ASSERT_TRUE(GenerateBenchmarkScenario(*plain, world, PaperBenchmarkSet(), seed, &a).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*pinned, world, PaperBenchmarkSet(), seed, &b).ok());
    EXPECT_EQ(a.robot_start.x, b.robot_start.x);
    EXPECT_EQ(a.goal.y, b.goal.y);
    ASSERT_EQ(a.humans.size(), b.humans.size());
    EXPECT_EQ(a.humans[0].start.x, b.humans[0].start.x);
  }
  // The evaluation overlay the launcher lays for the server says the same.
  Model over;
  ASSERT_TRUE(LoadModel(testing::SourcePath("configs/profiles/table1.pbtxt") + "," +
                            testing::SourcePath("configs/eval/empty_arena.pbtxt"),
                        &over)
                  .ok());
  const config::EnvConfig bench_defaults = BenchmarkEnvOf(longer);
  EXPECT_EQ(over.cfg.scenario().min_start_goal_m(), bench_defaults.scenario().min_start_goal_m());
  EXPECT_EQ(over.cfg.scenario().wall_margin_m(), bench_defaults.scenario().wall_margin_m());
  EXPECT_EQ(over.cfg.scenario().spawn_clearance_factor(),
            bench_defaults.scenario().spawn_clearance_factor());
  EXPECT_EQ(over.cfg.pedestrians().social_force().speed_jitter_std_mps(), 0.0);
}

TEST(ConfigOverlayTest, ShippedOverlaysStackAsDzCrowdsWasTrained) {
  // dz_crowds' last run (docs/reproducing.md): every shipped overlay on table1.
  std::string stack = testing::SourcePath("configs/profiles/table1.pbtxt");
  for (const char* o : {"semantic", "standing_on_path", "varied_crowds", "step_cost"})
    stack += "," + testing::SourcePath(std::string("configs/training/") + o + ".pbtxt");
  Model m;
  const Status st = LoadModel(stack, &m);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(m.cfg.scenario().num_humans_min(), 1);
  EXPECT_DOUBLE_EQ(m.cfg.reward().distance_step_cost(), 0.02);
  EXPECT_DOUBLE_EQ(m.cfg.scenario().standing_on_path_fraction(), 0.5);
  EXPECT_EQ(m.cfg.reward().progress_mode(), config::PROGRESS_DISTANCE);  // semantic's stays
  config::EnvConfig c = m.cfg;
  c.mutable_scenario()->set_num_humans_min(-1);
  Model bad;
  const Status b = BuildModel(c, "x", &bad);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.message().find("num_humans_min"), std::string::npos) << b.ToString();
}

}  // namespace
}  // namespace navsafe

namespace navsafe {
namespace {

TEST(ConfigOverlayTest, LaterFilesOverrideScalarsAndReplaceLists) {
  const std::string overlay = testing::WriteTemp("overlay.pbtxt",
                                                 "scenario { standing_fraction: 0.25 }\n"
                                                 "reward { progress_mode: PROGRESS_DISTANCE }\n"
                                                 "curriculum { stage_humans: [3, 4] }\n");
  const std::string base = testing::SourcePath("configs/profiles/table1.pbtxt");
  config::EnvConfig plain, merged;
  ASSERT_TRUE(LoadEnvConfig(base, &plain).ok());
  Status st = LoadEnvConfig(base + "," + overlay, &merged);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_DOUBLE_EQ(merged.scenario().standing_fraction(), 0.25);
  EXPECT_EQ(merged.reward().progress_mode(), config::PROGRESS_DISTANCE);
  ASSERT_EQ(merged.curriculum().stage_humans_size(), 2);  // replaced, not appended
  EXPECT_EQ(merged.curriculum().stage_humans(1), 4);
  // Everything the overlay leaves alone is the profile's.
  EXPECT_EQ(merged.pedestrians().classes_size(), plain.pedestrians().classes_size());
  EXPECT_DOUBLE_EQ(merged.reward().near_obstacle_penalty(), plain.reward().near_obstacle_penalty());
  EXPECT_EQ(merged.profile(), "table1");
  EXPECT_TRUE(merged.curriculum().enabled());
}

TEST(ConfigOverlayTest, ErrorsNameTheOverlayFile) {
  const std::string bad =
      testing::WriteTemp("bad_overlay.pbtxt", "scenario { no_such_field: 1 }\n");
  config::EnvConfig cfg;
  Status st = LoadEnvConfig(testing::SourcePath("configs/profiles/table1.pbtxt") + "," + bad, &cfg);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("bad_overlay.pbtxt"), std::string::npos) << st.ToString();
  st = LoadEnvConfig(testing::SourcePath("configs/profiles/table1.pbtxt") + ",", &cfg);
  EXPECT_FALSE(st.ok());
}

TEST(ConfigOverlayTest, ShippedTrainingOverlayValidates) {
  Model m;
  Status st = LoadModel(testing::SourcePath("configs/profiles/table1.pbtxt") + "," +
                            testing::SourcePath("configs/training/semantic.pbtxt"),
                        &m);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_GT(m.cfg.scenario().standing_fraction(), 0.0);
  config::EnvConfig c = m.cfg;
  c.mutable_scenario()->set_standing_fraction(1.5);
  Model bad;
  st = BuildModel(c, "x", &bad);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("standing_fraction"), std::string::npos);
}

}  // namespace
}  // namespace navsafe
