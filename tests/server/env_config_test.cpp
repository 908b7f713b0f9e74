// One env fingerprint over the wire: a real navsafe-server reports the
// fingerprint of the env config it plays, sends that config on request
// (CONTROL_GET_ENV_CONFIG), and Client::CheckEnvConfig names the fields in
// which another config differs.
#include "navsafe/common/env_fingerprint.h"
#include "navsafe/common/model.h"
#include "test_support.h"

namespace navsafe {
namespace {

using testing::ClientOpts;
using testing::MakeTestDds;
using testing::StartServer;
using testing::WriteServerConfig;

TEST(EnvConfigTest, ServerReportsItsFingerprintAndSendsItsConfig) {
  auto t = MakeTestDds("envcfg");
  const std::string cfg = WriteServerConfig(t, "server", "num_envs: 1\n");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  std::unique_ptr<client::Client> c;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t), &c).ok());
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::ServerInfo si;
  ASSERT_TRUE(c->Server(id, &si));

  Model paper;
  ASSERT_TRUE(
      LoadModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt", &paper).ok());
  EXPECT_EQ(si.status.env_fingerprint(), EnvFingerprint(paper.cfg));
  EXPECT_TRUE(c->CheckEnvConfig(si, paper.cfg, 10.0).ok());

  // The config itself: the canonical form of what the server loaded.
  config::EnvConfig got;
  uint64_t fp = 0;
  Status st = c->GetEnvConfig(id, 10.0, &got, &fp);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(fp, si.status.env_fingerprint());
  EXPECT_EQ(EnvFingerprint(got), fp);
  EXPECT_TRUE(EnvConfigDiff(got, paper.cfg).empty());

  // Another env: refused with the fields named, the server's value first.
  config::EnvConfig other = paper.cfg;
  other.mutable_world()->set_dt_s(0.25);
  other.mutable_robot()->set_v_max_mps(0.7);
  st = c->CheckEnvConfig(si, other, 10.0);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("world.dt_s: 0.1 vs 0.25"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("robot.v_max_mps:"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("server '" + id + "'"), std::string::npos) << st.message();
  srv.Stop();
}

}  // namespace
}  // namespace navsafe
