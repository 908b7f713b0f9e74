// One env fingerprint: equal configs hash equal whatever their spelling,
// any value change changes it, and the diff names the field.
#include "navsafe/common/env_fingerprint.h"

#include <gtest/gtest.h>

#include "navsafe/common/model.h"

namespace navsafe {
namespace {

config::EnvConfig Built(const config::EnvConfig& in) {
  Model m;
  Status st = BuildModel(in, "test", &m);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m.cfg;
}

TEST(EnvFingerprintTest, UnsetAndExplicitDefaultAreOneConfig) {
  config::EnvConfig a;
  config::EnvConfig b;
  b.mutable_world()->set_dt_s(b.world().dt_s());  // the default, spelt out
  b.mutable_robot()->set_v_max_mps(b.robot().v_max_mps());
  EXPECT_EQ(EnvFingerprint(Built(a)), EnvFingerprint(Built(b)));
  EXPECT_TRUE(EnvConfigDiff(Built(a), Built(b)).empty());
  EXPECT_NE(EnvFingerprint(a), 0u);
}

TEST(EnvFingerprintTest, AValueChangeChangesItAndTheDiffNamesTheField) {
  config::EnvConfig a;
  config::EnvConfig b;
  b.mutable_world()->set_dt_s(0.2);
  b.mutable_reward()->set_variant(config::REWARD_STATIC);
  EXPECT_NE(EnvFingerprint(Built(a)), EnvFingerprint(Built(b)));
  const auto d = EnvConfigDiff(Built(a), Built(b));
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].rfind("world.dt_s: 0.1 vs 0.2", 0), 0u) << d[0];
  EXPECT_EQ(d[1].rfind("reward.variant:", 0), 0u) << d[1];
}

TEST(EnvFingerprintTest, PresenceThatTheSimulationReadsIsKept) {
  // num_static_obstacles_min set to its default 0 draws the obstacle count
  // per episode; unset, every episode has num_static_obstacles.
  config::EnvConfig a;
  config::EnvConfig b;
  b.mutable_world()->set_num_static_obstacles_min(0);
  EXPECT_NE(EnvFingerprint(a), EnvFingerprint(b));
  const auto d = EnvConfigDiff(a, b);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0], "world.num_static_obstacles_min: (unset) vs 0");
}

TEST(EnvFingerprintTest, MapPathsCompareByFileName) {
  config::EnvConfig a;
  config::EnvConfig b;
  a.mutable_world()->set_map_yaml("/home/x/navsafe/configs/maps/office.yaml");
  b.mutable_world()->set_map_yaml("/srv/configs/maps/office.yaml");
  EXPECT_EQ(EnvFingerprint(a), EnvFingerprint(b));
  b.mutable_world()->set_map_yaml("/srv/configs/maps/hall.yaml");
  EXPECT_NE(EnvFingerprint(a), EnvFingerprint(b));
}

TEST(EnvFingerprintTest, TextRoundTripKeepsTheFingerprint) {
  Model m;
  ASSERT_TRUE(
      LoadModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/table1.pbtxt", &m).ok());
  const std::string text = EnvConfigToText(m.cfg);
  config::EnvConfig back;
  ASSERT_TRUE(EnvConfigFromText(text, &back).ok());
  EXPECT_EQ(EnvFingerprint(back), EnvFingerprint(m.cfg));
  EXPECT_TRUE(EnvConfigDiff(back, m.cfg).empty());
  EXPECT_FALSE(EnvConfigFromText("world { dt_s: \"x\" }", &back).ok());
  // The repeated class table is compared entry by entry.
  config::EnvConfig other = m.cfg;
  other.mutable_pedestrians()->mutable_classes(0)->set_radius_m(0.9);
  const auto d = EnvConfigDiff(m.cfg, other);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].rfind("pedestrians.classes[0].radius_m:", 0), 0u) << d[0];
}

}  // namespace
}  // namespace navsafe
