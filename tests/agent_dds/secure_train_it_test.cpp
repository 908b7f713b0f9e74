// A secured lockstep training run end to end: `navsafe security init`
// makes the certificates, a navsafe-server and `navsafe-agent train
// --backend dds` join with NAVSAFE_SECURITY, and a few PPO updates finish
// over the authenticated, encrypted topics (the server offers no
// shared-memory channel under security, so every step goes over DDS). An
// unsecured learner against the same server finds none. Real processes on
// loopback, the test's own domain and partition, bounded waits.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "agent_dds_support.h"

namespace navsafe {
namespace testing {
namespace {

std::string InitSecurity(const TestDds& t) {
  const std::string dir = t.dir + "/security";
  server::ChildProcess p;
  EXPECT_TRUE(
      p.Start({NAVSAFE_LAUNCHER_EXE, "security", "init", dir}, {}, t.dir + "/init.log").ok());
  int code = -1;
  if (!p.Wait(60.0, &code)) p.Kill();
  EXPECT_EQ(code, 0) << p.ReadLog();
  return dir;
}

TEST(SecureDdsTraining, LockstepTrainingRunsSecuredEndToEnd) {
  auto t = MakeTestDds("sectrain");
  const std::string sec = InitSecurity(t);
  const std::map<std::string, std::string> secured = {{"NAVSAFE_SECURITY", sec}};
  const std::string env = WriteEnvConfig(t, "env", 60);
  server::ChildProcess srv;
  ASSERT_TRUE(
      StartServer(t, WriteTrainServerConfig(t, "s", env, 4), "server", &srv, {}, secured).ok());
  const std::string agent = WriteAgentConfig(t, "agent", TinyAgent(4));

  // Without security the learner meets no server.
  server::ChildProcess plain;
  ASSERT_TRUE(StartAgent(t,
                         {"train", "--env", env, "--agent", agent, "--out-dir", t.dir + "/plain",
                          "--total-steps", "128", "--backend", "dds", "--discovery-timeout", "4",
                          "--quiet"},
                         "plain", &plain)
                  .ok());
  int code = -1;
  if (!plain.Wait(60.0, &code)) plain.Kill();
  EXPECT_NE(code, 0) << "an unsecured learner trained on a secured server:\n" << plain.ReadLog();

  // Secured: 3 updates of 4 envs x 16 steps.
  const std::string out = t.dir + "/run";
  server::ChildProcess learner;
  ASSERT_TRUE(
      StartAgent(t,
                 {"train", "--env", env, "--agent", agent, "--out-dir", out, "--total-steps", "192",
                  "--backend", "dds", "--discovery-timeout", "30", "--quiet"},
                 "learner", &learner, secured)
          .ok());
  code = -1;
  const bool done = learner.Wait(180.0, &code);
  if (!done) learner.Kill();
  ASSERT_TRUE(done) << learner.ReadLog();
  ASSERT_EQ(code, 0) << learner.ReadLog() << "\nserver:\n" << srv.ReadLog();
  const auto lines = ReadLines(out + "/train_log.jsonl");
  ASSERT_GE(lines.size(), 3u) << learner.ReadLog();
  EXPECT_GE(JsonInt(lines.back(), "env_steps"), 192);
  EXPECT_TRUE(std::filesystem::exists(out + "/latest.ckpt"));
  const std::string learner_log = learner.ReadLog();
  EXPECT_NE(learner_log.find("joins as role learner"), std::string::npos) << learner_log;
  EXPECT_EQ(srv.Stop(5.0), 0);
  const std::string server_log = srv.ReadLog();
  EXPECT_NE(server_log.find("joins as role server"), std::string::npos) << server_log;
  EXPECT_NE(server_log.find("no shared-memory lockstep channel"), std::string::npos) << server_log;
}

}  // namespace
}  // namespace testing
}  // namespace navsafe
