// Agent config: defaults, text/JSON loading, validation errors that name
// the file, field and value, and the variant switch.
#include "navsafe/agent/agent_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

namespace navsafe {
namespace agent {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string p = (std::filesystem::temp_directory_path() /
                         ("navsafe_agentcfg_" + std::to_string(::getpid()) + "_" + name))
                            .string();
  std::ofstream(p) << text;
  return p;
}

TEST(AgentConfigTest, DefaultsAreTheCalibratedOnes) {
  const pb::AgentConfig c = DefaultAgentConfig();
  EXPECT_TRUE(ValidateAgentConfig(c, "defaults").ok());
  EXPECT_DOUBLE_EQ(c.ppo().gamma(), 0.99);
  EXPECT_DOUBLE_EQ(c.ppo().gae_lambda(), 0.95);
  EXPECT_DOUBLE_EQ(c.ppo().clip_range(), 0.2);
  EXPECT_DOUBLE_EQ(c.ppo().learning_rate(), 3e-4);
  EXPECT_EQ(c.ppo().num_envs(), 64);
  EXPECT_EQ(c.ppo().rollout_steps(), 128);
  EXPECT_EQ(c.ppo().epochs(), 4);
  EXPECT_EQ(c.ppo().minibatch_size(), 2048);
  EXPECT_DOUBLE_EQ(c.ppo().entropy_coef(), 0.005);
  EXPECT_DOUBLE_EQ(c.ppo().value_coef(), 0.5);
  EXPECT_DOUBLE_EQ(c.ppo().max_grad_norm(), 0.5);
  EXPECT_DOUBLE_EQ(c.network().init_log_std(), -0.5);
  EXPECT_EQ(c.network().lstm_hidden(), 64);
  EXPECT_EQ(c.network().max_humans_read(), 10);
  ASSERT_EQ(c.network().lidar_sizes_size(), 3);
  EXPECT_EQ(c.network().lidar_sizes(0), 256);
  ASSERT_EQ(c.network().mlp_sizes_size(), 3);
  EXPECT_EQ(c.network().mlp_sizes(1), 96);
  ASSERT_EQ(c.network().shared_sizes_size(), 1);
  EXPECT_EQ(c.network().shared_sizes(0), 128);
}

TEST(AgentConfigTest, LoadsTextAndJson) {
  const std::string t = Write("a.pbtxt", "variant: VARIANT_SZ\nppo { epochs: 3 }\n");
  pb::AgentConfig c;
  ASSERT_TRUE(LoadAgentConfig(t, &c).ok());
  EXPECT_EQ(c.variant(), pb::VARIANT_SZ);
  EXPECT_EQ(c.ppo().epochs(), 3);
  EXPECT_EQ(c.network().lidar_sizes_size(), 3);  // defaults filled
  const std::string j = Write("a.json", "{\"network\": {\"lstmHidden\": 32}}");
  ASSERT_TRUE(LoadAgentConfig(j, &c).ok());
  EXPECT_EQ(c.network().lstm_hidden(), 32);
  std::remove(t.c_str());
  std::remove(j.c_str());
}

TEST(AgentConfigTest, ErrorsNameFileFieldAndValue) {
  const std::string bad = Write("bad.pbtxt", "ppo { gamma: 1.5 }\n");
  pb::AgentConfig c;
  Status st = LoadAgentConfig(bad, &c);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find(bad), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("ppo.gamma"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("1.5"), std::string::npos) << st.message();

  const std::string syntax = Write("syntax.pbtxt", "ppo { epochs: three }\n");
  st = LoadAgentConfig(syntax, &c);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("line 1"), std::string::npos) << st.message();

  const std::string nan = Write("nan.pbtxt", "ppo { learning_rate: nan }\n");
  st = LoadAgentConfig(nan, &c);
  EXPECT_NE(st.message().find("ppo.learning_rate"), std::string::npos) << st.message();

  const std::string sizes = Write("sizes.pbtxt", "network { lidar_sizes: [256, 0] }\n");
  st = LoadAgentConfig(sizes, &c);
  EXPECT_NE(st.message().find("network.lidar_sizes[1]"), std::string::npos) << st.message();

  const std::string cap = Write("cap.pbtxt", "ppo { log_std_cap: 5 }\n");
  st = LoadAgentConfig(cap, &c);
  EXPECT_NE(st.message().find("ppo.log_std_cap"), std::string::npos) << st.message();
  const std::string cap_end = Write("cap_end.pbtxt", "ppo { log_std_cap_final: -2 }\n");
  st = LoadAgentConfig(cap_end, &c);
  EXPECT_NE(st.message().find("needs ppo.log_std_cap"), std::string::npos) << st.message();

  const std::string tpen = Write("tpen.pbtxt", "ppo { timeout_reward: -2 }\n");
  st = LoadAgentConfig(tpen, &c);
  EXPECT_NE(st.message().find("only when ppo.timeout_terminates"), std::string::npos)
      << st.message();
  const std::string tinf =
      Write("tinf.pbtxt", "ppo { timeout_terminates: true timeout_reward: inf }\n");
  st = LoadAgentConfig(tinf, &c);
  EXPECT_NE(st.message().find("ppo.timeout_reward"), std::string::npos) << st.message();
  const std::string tok =
      Write("tok.pbtxt", "ppo { timeout_terminates: true timeout_reward: -2 }\n");
  EXPECT_TRUE(LoadAgentConfig(tok, &c).ok());

  // Each size within its bounds, but together more than memory allows.
  const std::string wide = Write("wide.pbtxt", "network { lidar_sizes: [65536, 65536] }\n");
  st = LoadAgentConfig(wide, &c);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("make the layers smaller"), std::string::npos) << st.message();
  const std::string roll = Write("roll.pbtxt", "ppo { num_envs: 65536 rollout_steps: 1000000 }\n");
  st = LoadAgentConfig(roll, &c);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("ppo.num_envs × ppo.rollout_steps"), std::string::npos)
      << st.message();
  std::remove(wide.c_str());
  std::remove(roll.c_str());

  EXPECT_EQ(LoadAgentConfig("/nonexistent/agent.pbtxt", &c).code(), Status::kNotFound);
  for (const auto& p : {bad, syntax, nan, sizes, cap, cap_end, tpen, tinf, tok})
    std::remove(p.c_str());
}

// Every agent config the project ships (configs/agent/ with its folders,
// and beside each shipped policy) loads and passes validation.
TEST(AgentConfigTest, EveryShippedAgentConfigLoads) {
  namespace fs = std::filesystem;
  const fs::path root(NAVSAFE_SOURCE_DIR);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root / "configs/agent")) {
    if (e.path().extension() == ".pbtxt") files.push_back(e.path());
  }
  for (const char* profile : {"table1", "paper"}) {
    for (const auto& e : fs::directory_iterator(root / "policies" / profile)) {
      const std::string name = e.path().filename().string();
      if (name.size() > 19 && name.substr(name.size() - 19) == ".agent_config.pbtxt")
        files.push_back(e.path());
    }
  }
  EXPECT_GE(files.size(), 25u);  // 11 in configs/agent, 6 in paper_polish/, 8 policies
  for (const auto& f : files) {
    pb::AgentConfig c;
    const Status st = LoadAgentConfig(f.string(), &c);
    EXPECT_TRUE(st.ok()) << f << ": " << st.ToString();
  }
}

TEST(AgentConfigTest, VariantSetsRewardZoneAndEncoder) {
  pb::Variant v;
  EXPECT_FALSE(ParseVariant("lstm", &v).ok());
  ASSERT_TRUE(ParseVariant("dz", &v).ok());
  EXPECT_EQ(v, pb::VARIANT_DZ);

  pb::AgentConfig a = DefaultAgentConfig();
  config::EnvConfig e;
  ApplyVariant(pb::VARIANT_RAW, &a, &e);
  EXPECT_EQ(e.reward().variant(), config::REWARD_BASE);
  EXPECT_EQ(e.observation().zone_model(), config::ZONE_STATIC);
  EXPECT_EQ(EffectiveEncoder(a), pb::ENCODER_NONE);

  ApplyVariant(pb::VARIANT_SZ, &a, &e);
  EXPECT_EQ(e.reward().variant(), config::REWARD_STATIC);
  EXPECT_EQ(e.observation().zone_model(), config::ZONE_STATIC);
  EXPECT_EQ(EffectiveEncoder(a), pb::ENCODER_LSTM);

  e.mutable_zones()->set_dynamic_model(config::ZONE_DYNAMIC_DISC);
  a.mutable_network()->set_encoder(pb::ENCODER_MLP);
  ApplyVariant(pb::VARIANT_DZ, &a, &e);
  EXPECT_EQ(e.reward().variant(), config::REWARD_DYNAMIC);
  EXPECT_EQ(e.observation().zone_model(), config::ZONE_DYNAMIC_DISC);
  EXPECT_EQ(EffectiveEncoder(a), pb::ENCODER_MLP);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
