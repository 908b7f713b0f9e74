// Checkpoints: atomic write + read round trip, and clear errors for
// missing, truncated, corrupted, foreign and mismatched files.
#include "navsafe/agent/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "navsafe/agent/agent_config.h"
#include "test_util.h"

namespace navsafe {
namespace agent {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("navsafe_ckpt_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::string ReadAll(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteAll(const std::string& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

pb::AgentConfig SmallConfig() {
  pb::AgentConfig cfg;
  cfg.set_variant(pb::VARIANT_DZ);
  cfg.mutable_network()->set_lstm_hidden(6);
  cfg.mutable_network()->add_lidar_sizes(8);
  cfg.mutable_network()->add_shared_sizes(8);
  return cfg;
}

struct Saved {
  std::string path;
  ObsLayout layout = testing::MakeLayout(12, 4, 3);
  std::unique_ptr<Policy> policy;
  Saved() : path(TempPath("ok.ckpt")) {
    policy = std::make_unique<Policy>(SmallConfig(), layout);
    policy->Init(5);
    Rng rng(1);
    std::vector<float> obs(20 * layout.size);
    for (int r = 0; r < 20; ++r)
      testing::RandomObs(layout, r % 5, &rng, obs.data() + r * layout.size);
    policy->normalizer().Update(obs.data(), 20);
    pb::Checkpoint c;
    PolicyToCheckpoint(*policy, &c);
    c.set_env_steps(1234);
    EXPECT_TRUE(WriteCheckpointFile(path, c).ok());
  }
  ~Saved() { std::remove(path.c_str()); }
};

TEST(CheckpointTest, RoundTripRestoresPolicyExactly) {
  Saved s;
  EXPECT_FALSE(std::filesystem::exists(s.path + ".tmp"));
  pb::Checkpoint c;
  ASSERT_TRUE(ReadCheckpointFile(s.path, &c).ok());
  EXPECT_EQ(c.env_steps(), 1234);
  std::unique_ptr<Policy> p;
  ASSERT_TRUE(MakePolicyFromCheckpoint(c, s.layout, &p).ok());
  EXPECT_EQ(p->net().params().values(), s.policy->net().params().values());
  Rng rng(2);
  std::vector<float> obs(3 * s.layout.size);
  for (int r = 0; r < 3; ++r)
    testing::RandomObs(s.layout, r + 1, &rng, obs.data() + r * s.layout.size);
  std::vector<Action> a1(3), a2(3);
  ActionBox box;
  s.policy->Act(obs.data(), 3, true, nullptr, box, a1.data(), nullptr);
  p->Act(obs.data(), 3, true, nullptr, box, a2.data(), nullptr);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a1[i].v_mps, a2[i].v_mps);
    EXPECT_EQ(a1[i].w_radps, a2[i].w_radps);
  }
}

TEST(CheckpointTest, MissingFileIsNotFound) {
  pb::Checkpoint c;
  const Status st = ReadCheckpointFile(TempPath("does_not_exist.ckpt"), &c);
  EXPECT_EQ(st.code(), Status::kNotFound);
}

TEST(CheckpointTest, TruncatedFileIsCorrupt) {
  Saved s;
  const std::string data = ReadAll(s.path);
  for (size_t keep : {size_t(0), size_t(10), size_t(24), data.size() / 2, data.size() - 1}) {
    WriteAll(s.path, data.substr(0, keep));
    pb::Checkpoint c;
    const Status st = ReadCheckpointFile(s.path, &c);
    EXPECT_EQ(st.code(), Status::kCorrupt) << keep << ": " << st.ToString();
    EXPECT_NE(st.message().find("truncated"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find(s.path), std::string::npos) << st.message();
  }
}

TEST(CheckpointTest, FlippedByteIsCorrupt) {
  Saved s;
  std::string data = ReadAll(s.path);
  data[data.size() / 2] ^= 0x5a;
  WriteAll(s.path, data);
  pb::Checkpoint c;
  const Status st = ReadCheckpointFile(s.path, &c);
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_NE(st.message().find("hash"), std::string::npos) << st.message();
}

TEST(CheckpointTest, ForeignFileIsRejected) {
  const std::string p = TempPath("foreign.ckpt");
  WriteAll(p, "profile: \"table1\"\nworld { dt_s: 0.1 }\n and more text to pass the header");
  pb::Checkpoint c;
  const Status st = ReadCheckpointFile(p, &c);
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_NE(st.message().find("magic"), std::string::npos) << st.message();
  std::remove(p.c_str());
}

TEST(CheckpointTest, WrongFormatVersionIsRejected) {
  const std::string p = TempPath("version.ckpt");
  pb::Checkpoint c;
  c.set_format_version(99);
  ASSERT_TRUE(WriteCheckpointFile(p, c).ok());
  const Status st = ReadCheckpointFile(p, &c);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("format_version 99"), std::string::npos) << st.message();
  std::remove(p.c_str());
}

TEST(CheckpointTest, MismatchedNetworkOrLayoutIsRejected) {
  Saved s;
  pb::Checkpoint c;
  ASSERT_TRUE(ReadCheckpointFile(s.path, &c).ok());
  // Another observation layout.
  std::unique_ptr<Policy> p;
  Status st = MakePolicyFromCheckpoint(c, testing::MakeLayout(12, 5, 3), &p);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("max_humans"), std::string::npos) << st.message();
  // Another network into an existing policy.
  pb::AgentConfig other = SmallConfig();
  other.mutable_network()->set_lstm_hidden(7);
  Policy q(other, s.layout);
  st = PolicyFromCheckpoint(c, &q);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("lstm"), std::string::npos) << st.message();
  // Parameters of the right names but the wrong byte count.
  pb::Checkpoint cut = c;
  cut.set_params(c.params().substr(0, c.params().size() - 4));
  Policy r(SmallConfig(), s.layout);
  st = PolicyFromCheckpoint(cut, &r);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("params"), std::string::npos) << st.message();
  // A NaN weight.
  pb::Checkpoint nan = c;
  std::string bytes = c.params();
  const float q_nan = std::nanf("");
  std::memcpy(&bytes[8], &q_nan, 4);
  nan.set_params(bytes);
  st = PolicyFromCheckpoint(nan, &r);
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_NE(st.message().find("params[2]"), std::string::npos) << st.message();
}

// The network is built from the checkpoint's own agent config: a config
// that no config file could pass (a hand-edited, re-signed checkpoint) is
// refused before anything is allocated.
TEST(CheckpointTest, InvalidAgentConfigInsideIsRefusedBeforeBuilding) {
  Saved s;
  pb::Checkpoint c;
  ASSERT_TRUE(ReadCheckpointFile(s.path, &c).ok());
  std::unique_ptr<Policy> p;
  ASSERT_TRUE(MakePolicyFromCheckpoint(c, s.layout, &p).ok());
  pb::Checkpoint huge = c;
  huge.mutable_agent()->mutable_network()->set_lidar_sizes(0, 2000000000);
  Status st = MakePolicyFromCheckpoint(huge, s.layout, &p);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("checkpoint's agent config"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("network.lidar_sizes[0]"), std::string::npos) << st.message();
  pb::Checkpoint clip = c;
  clip.mutable_agent()->mutable_network()->set_obs_clip(std::nan(""));
  st = MakePolicyFromCheckpoint(clip, s.layout, &p);
  EXPECT_NE(st.message().find("network.obs_clip"), std::string::npos) << st.message();
}

TEST(CheckpointTest, UnwritableDirectoryIsIoError) {
  pb::Checkpoint c;
  c.set_format_version(kCheckpointFormatVersion);
  const Status st = WriteCheckpointFile("/nonexistent_dir_navsafe/x.ckpt", c);
  EXPECT_EQ(st.code(), Status::kIoError);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
