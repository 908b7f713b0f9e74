// Shared helpers of the DDS service tests: a private DDS domain and
// partition per test process (from its pid), a temp dir for configs and
// logs, server processes on loopback, and client options to match.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "navsafe/client/client.h"
#include "navsafe/common/child_process.h"

namespace navsafe {
namespace testing {

// Removes the test's temp dir unless the test failed (its logs then stay).
struct TempDir {
  std::string path;
  ~TempDir() {
    if (!path.empty() && !::testing::Test::HasFailure()) {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  }
};

struct TestDds {
  int domain = 0;
  std::string partition;
  std::string dir;
  std::shared_ptr<TempDir> cleanup;
};

// Domain 1..200 from the pid (parallel test processes rarely collide, and a
// collision is harmless: the partition is unique too).
inline TestDds MakeTestDds(const std::string& name) {
  TestDds t;
  std::random_device rd;
  t.domain = 1 + int((unsigned(getpid()) * 7u + rd() % 3u) % 200u);
  t.partition =
      "test-" + name + "-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 100000);
  char tmpl[] = "/tmp/navsafe-test-XXXXXX";
  const char* d = mkdtemp(tmpl);
  t.dir = d != nullptr ? d : "/tmp";
  if (d != nullptr) {
    t.cleanup = std::make_shared<TempDir>();
    t.cleanup->path = t.dir;
  }
  return t;
}

// A server config in t.dir: the paper profile, loopback, t's domain and
// partition, plus `body` (more ServerConfig fields).
inline std::string WriteServerConfig(const TestDds& t, const std::string& name,
                                     const std::string& body) {
  const std::string path = t.dir + "/" + name + ".pbtxt";
  std::ofstream f(path);
  f << "env_config: \"" << NAVSAFE_SOURCE_DIR << "/configs/profiles/paper.pbtxt\"\n"
    << "scenario_dir: \"" << NAVSAFE_SOURCE_DIR << "/configs/scenarios\"\n"
    << "status_period_s: 0.2\n"
    << body << "\n"
    << "dds { domain_id: " << t.domain << " partition: \"" << t.partition
    << "\" transport: TRANSPORT_LOOPBACK }\n";
  return path;
}

// `env_extra` adds to (or replaces) the test's environment, e.g.
// NAVSAFE_SECURITY.
inline Status StartServer(const TestDds& t, const std::string& config, const std::string& log_name,
                          server::ChildProcess* p, std::vector<std::string> extra = {},
                          const std::map<std::string, std::string>& env_extra = {}) {
  std::vector<std::string> argv = {NAVSAFE_SERVER_EXE, "--config", config};
  argv.insert(argv.end(), extra.begin(), extra.end());
  // The environment must not leak the developer's settings into the test.
  std::map<std::string, std::string> env = {{"NAVSAFE_DOMAIN_ID", std::to_string(t.domain)},
                                            {"NAVSAFE_PARTITION", t.partition},
                                            {"NAVSAFE_TRANSPORT", "loopback"},
                                            {"NAVSAFE_SERVER_ID", ""},
                                            {"NAVSAFE_SECURITY", ""}};
  for (const auto& [k, v] : env_extra) env[k] = v;
  return p->Start(argv, env, t.dir + "/" + log_name + ".log");
}

inline client::ClientOptions ClientOpts(const TestDds& t, const std::string& id = "") {
  client::ClientOptions o;
  o.apply_environment = false;
  o.dds.domain_id = t.domain;
  o.dds.partition = t.partition;
  o.dds.transport = dds::Transport::kLoopback;
  o.client_id = id;
  return o;
}

// Waits (≤ timeout_s) until `pred` holds, polling.
template <class Pred>
bool Eventually(double timeout_s, Pred pred) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(int64_t(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

// The one server of a fresh domain: waits for it and returns its id.
inline std::string OnlyServerId(client::Client& c, double timeout_s = 20.0) {
  Status st = c.WaitForServers(1, timeout_s);
  if (!st.ok()) return "";
  auto v = c.Servers();
  return v.empty() ? "" : v[0].server_id;
}

}  // namespace testing
}  // namespace navsafe
