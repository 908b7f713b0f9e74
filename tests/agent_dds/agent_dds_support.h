// Helpers of the learner's DDS tests: on top of tests/server/test_support.h
// (private domain + partition per test process, temp dir, server processes
// on loopback), env/server/agent configs written into the test's temp dir
// and navsafe-agent processes with the test's DDS environment.
#pragma once

#include <google/protobuf/text_format.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/agent_config.h"
#include "navsafe/common/model.h"
#include "test_support.h"

namespace navsafe {
namespace testing {

// The paper profile with a shorter episode limit (timeouts happen within a
// test's steps), written to t.dir/<name>.pbtxt.
inline std::string WriteEnvConfig(const TestDds& t, const std::string& name, int max_steps) {
  config::EnvConfig env;
  const Status st =
      LoadEnvConfig(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt", &env);
  EXPECT_TRUE(st.ok()) << st.ToString();
  env.mutable_world()->set_max_steps(max_steps);
  std::string text;
  google::protobuf::TextFormat::PrintToString(env, &text);
  const std::string path = t.dir + "/" + name + ".pbtxt";
  std::ofstream(path) << text;
  return path;
}

// A lockstep training server of `num_envs` envs on `env_path`, plus `body`
// (whose fields replace the defaults written here).
inline std::string WriteTrainServerConfig(const TestDds& t, const std::string& name,
                                          const std::string& env_path, int num_envs,
                                          const std::string& body = "") {
  const std::string path = t.dir + "/" + name + ".pbtxt";
  std::ofstream f(path);
  f << "env_config: \"" << env_path << "\"\n"
    << "num_envs: " << num_envs << "\n";
  for (const char* d : {"mode: MODE_LOCKSTEP", "threads: 1", "auto_reset: true",
                        "world_state_every: 0", "status_period_s: 0.2", "id_check_s: 0.5"}) {
    const std::string line = d;
    if (body.find(line.substr(0, line.find(':') + 1)) == std::string::npos) f << line << "\n";
  }
  f << body << "\n"
    << "dds { domain_id: " << t.domain << " partition: \"" << t.partition
    << "\" transport: TRANSPORT_LOOPBACK }\n";
  return path;
}

// A small, fast agent config (raw variant: no LSTM) for `num_envs` envs.
inline agent::pb::AgentConfig TinyAgent(int num_envs) {
  agent::pb::AgentConfig a = agent::DefaultAgentConfig();
  a.set_variant(agent::pb::VARIANT_RAW);
  a.mutable_network()->clear_lidar_sizes();
  a.mutable_network()->add_lidar_sizes(32);
  a.mutable_network()->add_lidar_sizes(16);
  a.mutable_network()->clear_shared_sizes();
  a.mutable_network()->add_shared_sizes(32);
  a.mutable_ppo()->set_num_envs(num_envs);
  a.mutable_ppo()->set_rollout_steps(16);
  a.mutable_ppo()->set_minibatch_size(32);
  a.mutable_ppo()->set_epochs(1);
  a.mutable_trainer()->set_threads(1);
  a.mutable_trainer()->set_print_every_updates(0);
  a.mutable_trainer()->set_checkpoint_every_updates(0);
  a.mutable_trainer()->set_checkpoint_keep_every(0);
  return a;
}

inline std::string WriteAgentConfig(const TestDds& t, const std::string& name,
                                    const agent::pb::AgentConfig& a) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(a, &text);
  const std::string path = t.dir + "/" + name + ".pbtxt";
  std::ofstream(path) << text;
  return path;
}

// navsafe-agent with the test's DDS environment (flags may override it).
inline Status StartAgent(const TestDds& t, const std::vector<std::string>& args,
                         const std::string& log_name, server::ChildProcess* p,
                         const std::map<std::string, std::string>& env_extra = {}) {
  std::vector<std::string> argv = {NAVSAFE_AGENT_EXE};
  argv.insert(argv.end(), args.begin(), args.end());
  std::map<std::string, std::string> env = {{"NAVSAFE_DOMAIN_ID", std::to_string(t.domain)},
                                            {"NAVSAFE_PARTITION", t.partition},
                                            {"NAVSAFE_TRANSPORT", "loopback"},
                                            {"NAVSAFE_LEARNER_PORT", ""},
                                            {"NAVSAFE_SECURITY", ""}};
  for (const auto& [k, v] : env_extra) env[k] = v;
  return p->Start(argv, env, t.dir + "/" + log_name + ".log");
}

inline std::vector<std::string> ReadLines(const std::string& path) {
  std::vector<std::string> v;
  std::ifstream f(path);
  for (std::string line; std::getline(f, line);) {
    if (!line.empty()) v.push_back(line);
  }
  return v;
}

// Integer value of "key": in a JSON line (-1 if absent).
inline long long JsonInt(const std::string& line, const std::string& key) {
  const std::string k = "\"" + key + "\":";
  const size_t p = line.find(k);
  if (p == std::string::npos) return -1;
  return std::atoll(line.c_str() + p + k.size());
}

}  // namespace testing
}  // namespace navsafe
