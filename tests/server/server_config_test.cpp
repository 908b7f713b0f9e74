// Server configuration: loading, validation, environment overrides, ids,
// and the shipped configs under configs/server/.
#include "navsafe/server/server_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <set>

namespace navsafe {
namespace server {
namespace {

std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/navsafe-cfg-" + std::to_string(getpid()) + "-" + name;
  std::ofstream(path) << text;
  return path;
}

// Clears the NAVSAFE_* variables for the duration of a test.
class ServerConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* v : {"NAVSAFE_DOMAIN_ID", "NAVSAFE_PARTITION", "NAVSAFE_QOS_FILE",
                          "NAVSAFE_TRANSPORT", "NAVSAFE_DISCOVERY_SERVER", "NAVSAFE_SERVER_ID"}) {
      unsetenv(v);
    }
  }
  void TearDown() override { SetUp(); }
};

TEST_F(ServerConfigTest, LoadsTextAndResolvesPathsAgainstTheFile) {
  const std::string p =
      TempFile("a.pbtxt",
               "env_config: \"../profiles/paper.pbtxt\"\nnum_envs: 4\n"
               "dds { domain_id: 12 partition: \"exp-a\" transport: TRANSPORT_UDP }\n");
  server_config::ServerConfig c;
  ASSERT_TRUE(LoadServerConfig(p, &c).ok());
  ResolvedServerConfig r;
  Status st = ResolveServerConfig(c, "/some/dir", &r);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(r.env_config_path, "/some/dir/../profiles/paper.pbtxt");
  EXPECT_EQ(r.scenario_dir, "/some/dir/../scenarios");
  EXPECT_EQ(r.dds.domain_id, 12);
  EXPECT_EQ(r.dds.partition, "exp-a");
  EXPECT_EQ(r.dds.transport, dds::Transport::kUdp);
  EXPECT_FALSE(r.explicit_id);
  EXPECT_TRUE(dds::ValidateServerId(r.server_id).ok()) << r.server_id;
  std::remove(p.c_str());
}

TEST_F(ServerConfigTest, SyntaxErrorsNameFileAndLine) {
  const std::string p = TempFile("bad.pbtxt", "num_envs: 4\nnum_envz: 3\n");
  server_config::ServerConfig c;
  Status st = LoadServerConfig(p, &c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(p), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("line 2"), std::string::npos) << st.message();
  EXPECT_EQ(LoadServerConfig("/no/such/file.pbtxt", &c).code(), Status::kNotFound);
  std::remove(p.c_str());
}

TEST_F(ServerConfigTest, RejectsOutOfRangeFieldsByName) {
  struct Case {
    const char* text;
    const char* field;
  } cases[] = {
      {"num_envs: 0", "num_envs"},
      {"num_envs: 65", "num_envs"},
      {"threads: 0", "threads"},
      {"action_timeout_s: -1", "action_timeout_s"},
      {"action_timeout_s: nan", "action_timeout_s"},
      {"status_period_s: 0", "status_period_s"},
      {"num_humans: 100", "num_humans"},
      {"world_batch_rows: 0", "world_batch_rows"},
      {"world_batch_rows: 1025", "world_batch_rows"},
      {"world_batch_max_age_s: 3", "world_batch_max_age_s"},
      {"world_batch_max_age_s: -0.1", "world_batch_max_age_s"},
      {"server_id: \"bad id!\"", "server_id"},
      {"server_id: \"a/b\"", "server_id"},
      {"dds { domain_id: 300 }", "domain_id"},
      {"dds { partition: \"has space\" }", "partition"},
      {"dds { transport: TRANSPORT_DISCOVERY discovery_server: \"nohost\" }", "discovery_server"},
      {"benchmark_hard: true benchmark_crossing: true", "benchmark_crossing"},
      {"benchmark_set: \"circles\"", "benchmark_set"},
      {"benchmark_set: \"circle\" benchmark_hard: true", "benchmark_set"},
      // Seconds become int64 nanoseconds: 1e12 s used to overflow.
      {"action_timeout_s: 1e12", "action_timeout_s"},
      {"match_wait_s: 1e12", "match_wait_s"},
      {"status_period_s: 1e12", "status_period_s"},
      {"command_timeout_s: 1e12", "command_timeout_s"},
      {"id_check_s: 1e12", "id_check_s"},
      {"reply_table_size: 0", "reply_table_size"},
      {"reply_table_size: 5000", "reply_table_size"},
      {"client_quiet_s: 0", "client_quiet_s"},
      {"client_lost_grace_s: 100", "client_lost_grace_s"},
      {"ros2_bridge { enabled: true }", "ros2_bridge.enabled"},  // lockstep
      {"mode: MODE_REALTIME ros2_bridge { enabled: true domain_id: 233 }", "ros2_bridge.domain_id"},
      {"mode: MODE_REALTIME ros2_bridge { enabled: true robot_prefix: \"robot/\" }",
       "ros2_bridge.robot_prefix"},
      {"mode: MODE_REALTIME ros2_bridge { enabled: true robot_prefix: \"0robot\" }",
       "ros2_bridge.robot_prefix"},
  };
  for (const Case& k : cases) {
    server_config::ServerConfig c;
    const std::string p = TempFile("case.pbtxt", k.text);
    ASSERT_TRUE(LoadServerConfig(p, &c).ok()) << k.text;
    ResolvedServerConfig r;
    Status st = ResolveServerConfig(c, ".", &r);
    EXPECT_FALSE(st.ok()) << k.text;
    EXPECT_NE(st.message().find(k.field), std::string::npos) << k.text << ": " << st.message();
    std::remove(p.c_str());
  }
}

TEST_F(ServerConfigTest, EnvironmentOverridesTheFile) {
  server_config::ServerConfig c;
  c.mutable_dds()->set_domain_id(3);
  c.mutable_dds()->set_partition("file");
  setenv("NAVSAFE_DOMAIN_ID", "42", 1);
  setenv("NAVSAFE_PARTITION", "from-env", 1);
  setenv("NAVSAFE_TRANSPORT", "loopback", 1);
  setenv("NAVSAFE_SERVER_ID", "replica-7", 1);
  ResolvedServerConfig r;
  ASSERT_TRUE(ResolveServerConfig(c, ".", &r).ok());
  EXPECT_EQ(r.dds.domain_id, 42);
  EXPECT_EQ(r.dds.partition, "from-env");
  EXPECT_EQ(r.dds.transport, dds::Transport::kLoopback);
  EXPECT_EQ(r.server_id, "replica-7");
  EXPECT_TRUE(r.explicit_id);
  setenv("NAVSAFE_DOMAIN_ID", "233", 1);
  Status st = ResolveServerConfig(c, ".", &r);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("NAVSAFE_DOMAIN_ID"), std::string::npos) << st.message();
  setenv("NAVSAFE_DOMAIN_ID", "7x", 1);
  EXPECT_FALSE(ResolveServerConfig(c, ".", &r).ok());
  setenv("NAVSAFE_DOMAIN_ID", "7", 1);
  setenv("NAVSAFE_TRANSPORT", "carrier-pigeon", 1);
  st = ResolveServerConfig(c, ".", &r);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("carrier-pigeon"), std::string::npos);
}

TEST_F(ServerConfigTest, DerivedIdsAreValidAndDistinct) {
  std::set<std::string> ids;
  for (int i = 0; i < 50; ++i) {
    const std::string id = dds::DeriveServerId();
    EXPECT_TRUE(dds::ValidateServerId(id).ok()) << id;
    EXPECT_NE(id.find(std::to_string(getpid())), std::string::npos) << id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 50u);
  EXPECT_EQ(dds::DataPartition("exp", "srv-1"), "exp/srv-1");
  EXPECT_FALSE(dds::ValidateServerId("").ok());
  EXPECT_FALSE(dds::ValidateServerId(std::string(48, 'a')).ok());
  EXPECT_FALSE(dds::ValidateServerId("wild*card").ok());
}

TEST_F(ServerConfigTest, TransportsAndDiscoveryServerSyntax) {
  dds::Transport t;
  for (const char* n : {"shm_udp", "udp", "loopback", "discovery"}) {
    ASSERT_TRUE(dds::ParseTransport(n, &t).ok()) << n;
    EXPECT_STREQ(dds::TransportName(t), n);
  }
  EXPECT_FALSE(dds::ParseTransport("shm", &t).ok());
  dds::DdsOptions o;
  o.transport = dds::Transport::kDiscovery;
  o.discovery_server = "10.0.0.5:11811";
  EXPECT_TRUE(dds::ValidateDdsOptions(o).ok());
  o.discovery_server = "10.0.0.5";
  EXPECT_FALSE(dds::ValidateDdsOptions(o).ok());
  o.discovery_server = "10.0.0.5:70000";
  EXPECT_FALSE(dds::ValidateDdsOptions(o).ok());
}

TEST_F(ServerConfigTest, ShippedConfigsLoadAndValidate) {
  const std::string dir = std::string(NAVSAFE_SOURCE_DIR) + "/configs/server";
  for (const char* f :
       {"lockstep.pbtxt", "evaluation.pbtxt", "realtime.pbtxt", "multihost.pbtxt", "watch.pbtxt",
        "evaluation_hard.pbtxt", "evaluation_crossing.pbtxt", "evaluation_dense.pbtxt",
        "evaluation_circle.pbtxt", "evaluation_flows.pbtxt", "evaluation_standing.pbtxt",
        "evaluation_corridor.pbtxt", "evaluation_clutter.pbtxt", "evaluation_fast.pbtxt",
        "evaluation_crowd.pbtxt", "ros2.pbtxt"}) {
    server_config::ServerConfig c;
    Status st = LoadServerConfig(dir + "/" + f, &c);
    ASSERT_TRUE(st.ok()) << st.ToString();
    ResolvedServerConfig r;
    st = ResolveServerConfig(c, dir, &r);
    ASSERT_TRUE(st.ok()) << f << ": " << st.ToString();
    std::ifstream env(r.env_config_path);
    EXPECT_TRUE(env.good()) << f << " names a missing env config " << r.env_config_path;
  }
}

}  // namespace
}  // namespace server
}  // namespace navsafe
