// navsafe-agent learn + act as separate processes on loopback: two
// in-process workers complete updates and the learner drops the stale
// fragment of the slower one each update (one fragment per update); two
// DDS workers sharing a server's envs; and `run --backend dds` driving a
// server (own resets, episode limit; an env reset by another client,
// claimed with --takeover; a clean exit on SIGTERM).
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>

#include <filesystem>
#include <functional>

#include "agent_dds_support.h"
#include "distributed_wire.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/observation.h"

namespace navsafe {
namespace {

using testing::JsonInt;
using testing::MakeTestDds;
using testing::ReadLines;
using testing::StartAgent;
using testing::StartServer;
using testing::TestDds;

std::string Paper() { return std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt"; }

// Waits for a process; fails the test with its log when it does not exit 0
// in time (and kills it).
void ExpectExitsOk(server::ChildProcess* p, double timeout_s, const char* what) {
  int code = -1;
  const bool exited = p->Wait(timeout_s, &code);
  if (!exited) p->Kill();
  EXPECT_TRUE(exited) << what << " did not exit in " << timeout_s << " s:\n" << p->ReadLog();
  EXPECT_EQ(code, 0) << what << ":\n" << p->ReadLog();
}

// A learner keeps at most wire::kMaxConnections connections open: more are
// closed at once (a flood of idle connections cannot exhaust its threads),
// and the ones it kept still work.
TEST(LearnActTest, ConnectionsBeyondTheCapAreClosed) {
  auto t = MakeTestDds("conncap");
  const std::string agent = testing::WriteAgentConfig(t, "agent", testing::TinyAgent(4));
  const std::string out = t.dir + "/run", port_file = t.dir + "/port";
  server::ChildProcess learner;
  const std::vector<std::string> learn = {
      "learn", "--env",       Paper(),   "--variant",     "raw",  "--agent",
      agent,   "--out",       out,       "--total-steps", "1024", "--port",
      "0",     "--port-file", port_file, "--workers",     "1",    "--worker-timeout",
      "60",    "--quiet",     "--bind",  "127.0.0.1"};
  ASSERT_TRUE(StartAgent(t, learn, "learner", &learner).ok());
  int port = 0;
  ASSERT_TRUE(agent::wire::ReadPortFile(port_file, 30.0, &port).ok()) << learner.ReadLog();
  std::vector<int> fds;
  for (int k = 0; k < agent::wire::kMaxConnections + 8; ++k) {
    int fd = -1;
    ASSERT_TRUE(agent::wire::Connect("127.0.0.1", port, 5.0, &fd).ok()) << k;
    fds.push_back(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // The learner closes the extra ones: a read sees the end of the stream.
  int closed = 0;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int fd : fds) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) {
      char b;
      if (::recv(fd, &b, 1, MSG_DONTWAIT) == 0) ++closed;
    }
  }
  EXPECT_EQ(closed, 8);
  EXPECT_TRUE(learner.running()) << learner.ReadLog();
  for (int fd : fds) agent::wire::Close(fd);
  learner.Kill();
  EXPECT_NE(learner.ReadLog().find("refused"), std::string::npos) << learner.ReadLog();
}

TEST(LearnActTest, TwoWorkersOneFragmentPerUpdateDropsStaleOnes) {
  auto t = MakeTestDds("learnact");
  const std::string agent = testing::WriteAgentConfig(t, "agent", testing::TinyAgent(4));
  const std::string out = t.dir + "/run", port_file = t.dir + "/port";
  server::ChildProcess learner, w0, w1;
  // 16 updates of 4 envs × 16 steps.
  const std::vector<std::string> learn = {"learn",   "--env",
                                          Paper(),   "--variant",
                                          "raw",     "--agent",
                                          agent,     "--out",
                                          out,       "--total-steps",
                                          "1024",    "--port",
                                          "0",       "--port-file",
                                          port_file, "--workers",
                                          "2",       "--fragments-per-update",
                                          "1",       "--worker-timeout",
                                          "60",      "--quiet",
                                          "--bind",  "127.0.0.1"};
  ASSERT_TRUE(StartAgent(t, learn, "learner", &learner).ok());
  for (auto* w : {&w0, &w1}) {
    std::vector<std::string> act = {
        "act",    "--port-file",          port_file,           "--threads", "1",
        "--name", w == &w0 ? "w0" : "w1", "--connect-timeout", "60"};
    // One worker names the learner's host (by name), the other takes the default.
    if (w == &w1) act.insert(act.end(), {"--host", "localhost"});
    ASSERT_TRUE(StartAgent(t, act, w == &w0 ? "w0" : "w1", w).ok());
  }
  ExpectExitsOk(&learner, 120, "learn");
  ExpectExitsOk(&w0, 20, "act w0");
  ExpectExitsOk(&w1, 20, "act w1");
  const auto lines = ReadLines(out + "/train_log.jsonl");
  ASSERT_EQ(lines.size(), 16u) << learner.ReadLog();
  long long stale = 0;
  for (size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(JsonInt(lines[k], "update"), (long long)k + 1);
    EXPECT_EQ(JsonInt(lines[k], "fragments"), 1);
    EXPECT_EQ(JsonInt(lines[k], "envs"), 4);
    stale += JsonInt(lines[k], "stale_fragments");
  }
  // Both workers act on (nearly) every version; one fragment per version
  // is used, the other one arrives stale.
  EXPECT_GE(stale, 1) << learner.ReadLog() << "\n" << w0.ReadLog() << "\n" << w1.ReadLog();
  agent::pb::Checkpoint c;
  const Status st = agent::ReadCheckpointFile(out + "/final.ckpt", &c);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(c.updates(), 16);
  EXPECT_EQ(c.env_steps(), 1024);
  // The merged normaliser holds the observations of the used fragments
  // only (16 × 16 steps × 4 envs), not those of the stale ones.
  EXPECT_DOUBLE_EQ(c.normalizer().scan().count(), 1024.0);
  const std::string log = learner.ReadLog();
  EXPECT_NE(log.find("dropped a stale fragment"), std::string::npos) << log;
}

TEST(LearnActTest, DdsWorkersShareOneServer) {
  auto t = MakeTestDds("learnact-dds");
  const std::string env = testing::WriteEnvConfig(t, "env", 60);
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, testing::WriteTrainServerConfig(t, "s", env, 8), "s", &srv).ok());
  const std::string agent = testing::WriteAgentConfig(t, "agent", testing::TinyAgent(8));
  const std::string out = t.dir + "/run", port_file = t.dir + "/port";
  server::ChildProcess learner, w0, w1;
  // 4 updates of 2 fragments × 4 envs × 16 steps.
  ASSERT_TRUE(
      StartAgent(t, {"learn", "--env",       env,       "--variant",     "raw", "--agent",
                     agent,   "--out",       out,       "--total-steps", "512", "--port",
                     "0",     "--port-file", port_file, "--workers",     "2",   "--worker-timeout",
                     "60",    "--quiet"},
                 "learner", &learner)
          .ok());
  for (auto* w : {&w0, &w1}) {
    ASSERT_TRUE(StartAgent(t,
                           {"act", "--port-file", port_file, "--backend", "dds", "--threads", "1",
                            "--name", w == &w0 ? "w0" : "w1", "--discovery-timeout", "30"},
                           w == &w0 ? "w0" : "w1", w)
                    .ok());
  }
  ExpectExitsOk(&learner, 120, "learn");
  ExpectExitsOk(&w0, 20, "act w0");
  ExpectExitsOk(&w1, 20, "act w1");
  const auto lines = ReadLines(out + "/train_log.jsonl");
  ASSERT_EQ(lines.size(), 4u) << learner.ReadLog();
  for (const auto& l : lines) {
    EXPECT_EQ(JsonInt(l, "fragments"), 2) << l;
    EXPECT_EQ(JsonInt(l, "envs"), 8) << l;
    EXPECT_EQ(JsonInt(l, "invalid_transitions"), 0) << l;
  }
  // Each worker drove its share: even and odd env ids.
  EXPECT_NE(w0.ReadLog().find("4 dds env(s)"), std::string::npos) << w0.ReadLog();
  EXPECT_NE(w1.ReadLog().find("4 dds env(s)"), std::string::npos) << w1.ReadLog();
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

// A checkpoint of an untrained tiny raw policy for the paper layout; `edit`
// may change the env it records.
std::string WriteCheckpoint(const TestDds& t, const std::string& env_path,
                            const std::function<void(config::EnvConfig*)>& edit = nullptr) {
  Model m;
  EXPECT_TRUE(LoadModel(env_path, &m).ok());
  agent::pb::AgentConfig a = testing::TinyAgent(4);
  config::EnvConfig ec = m.cfg;
  agent::ApplyVariant(a.variant(), &a, &ec);
  if (edit) edit(&ec);
  agent::Policy p(a, MakeObsLayout(m));
  p.Init(3);
  agent::pb::Checkpoint c;
  agent::PolicyToCheckpoint(p, &c);
  *c.mutable_env() = ec;
  const std::string path = t.dir + "/policy.ckpt";
  EXPECT_TRUE(agent::WriteCheckpointFile(path, c).ok());
  return path;
}

TEST(RunDdsTest, ResetsItsEnvsAndStopsAfterTheEpisodes) {
  auto t = MakeTestDds("run-reset");
  const std::string env = testing::WriteEnvConfig(t, "env", 40);
  server::ChildProcess srv, run;
  ASSERT_TRUE(StartServer(t,
                          testing::WriteTrainServerConfig(t, "s", env, 2,
                                                          "auto_reset: false\n"
                                                          "client_lost_policy: CLIENT_LOST_RESET"),
                          "s", &srv)
                  .ok());
  const std::string ckpt = WriteCheckpoint(t, env);
  ASSERT_TRUE(StartAgent(t,
                         {"run", "--backend", "dds", "--checkpoint", ckpt, "--reset", "--episodes",
                          "5", "--discovery-timeout", "30"},
                         "run", &run)
                  .ok());
  ExpectExitsOk(&run, 60, "run");
  const std::string log = run.ReadLog();
  EXPECT_NE(log.find("5 episodes"), std::string::npos) << log;
  EXPECT_NE(log.find("own resets"), std::string::npos) << log;
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(RunDdsTest, RefusesAServerThatObservesOtherZones) {
  // The policy was trained with dynamic zone radii in its observation; the
  // server's env describes static ones: same layout, wrong numbers.
  auto t = MakeTestDds("run-zones");
  const std::string env = testing::WriteEnvConfig(t, "env", 40);
  const std::string ckpt = WriteCheckpoint(t, env, [](config::EnvConfig* ec) {
    ec->mutable_observation()->set_zone_model(config::ZONE_DYNAMIC);
  });
  server::ChildProcess srv, run;
  ASSERT_TRUE(StartServer(t, testing::WriteTrainServerConfig(t, "s", env, 1, "auto_reset: false"),
                          "s", &srv)
                  .ok());
  ASSERT_TRUE(StartAgent(t,
                         {"run", "--backend", "dds", "--checkpoint", ckpt, "--reset", "--episodes",
                          "1", "--discovery-timeout", "30"},
                         "run", &run)
                  .ok());
  int code = -1;
  ASSERT_TRUE(run.Wait(60.0, &code)) << run.ReadLog();
  EXPECT_NE(code, 0);
  const std::string log = run.ReadLog();
  EXPECT_NE(log.find("observes zone model 0 but the policy was trained on 1"), std::string::npos)
      << log;
  EXPECT_NE(log.find("--env-config"), std::string::npos) << log;
  EXPECT_EQ(srv.Stop(5.0), 0);
}

TEST(RunDdsTest, FollowsAnEnvResetElsewhereAndClaimsItWithTakeover) {
  auto t = MakeTestDds("run-follow");
  const std::string env = testing::WriteEnvConfig(t, "env", 40);
  server::ChildProcess srv, run;
  ASSERT_TRUE(StartServer(t,
                          testing::WriteTrainServerConfig(t, "s", env, 1,
                                                          "auto_reset: false\n"
                                                          "action_timeout_s: 0.2\n"
                                                          "timeout_policy: TIMEOUT_STOP"),
                          "s", &srv)
                  .ok());
  const std::string ckpt = WriteCheckpoint(t, env);
  // "The evaluator": resets the env (so it owns it) and never acts.
  std::unique_ptr<client::Client> ev;
  ASSERT_TRUE(client::Client::Create(testing::ClientOpts(t, "evaluator"), &ev).ok());
  const std::string sid = testing::OnlyServerId(*ev);
  ASSERT_FALSE(sid.empty());
  ASSERT_TRUE(StartAgent(t,
                         {"run", "--backend", "dds", "--checkpoint", ckpt, "--takeover",
                          "--episodes", "1", "--discovery-timeout", "30"},
                         "run", &run)
                  .ok());
  client::AttachOptions ao;
  ao.batched = false;
  ASSERT_TRUE(ev->Attach({{sid, 0}}, ao).ok());
  ExpectExitsOk(&run, 60, "run");
  const std::string log = run.ReadLog();
  EXPECT_NE(log.find("1 episodes"), std::string::npos) << log;
  EXPECT_NE(log.find("1 claimed"), std::string::npos) << log;
  // The episode ended by the policy's actions, not by substituted stops
  // alone: the server counted applied client actions.
  // (Counters travel with the heartbeat: the next one may still be due.)
  client::ServerInfo si;
  EXPECT_TRUE(testing::Eventually(
      5.0, [&] { return ev->Server(sid, &si) && si.status.counters().actions_applied() > 0; }))
      << si.status.counters().actions_applied() << " applied, "
      << si.status.counters().actions_foreign() << " foreign";
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(RunDdsTest, StopsCleanlyOnSigterm) {
  auto t = MakeTestDds("run-term");
  const std::string env = testing::WriteEnvConfig(t, "env", 40);
  server::ChildProcess srv, run;
  ASSERT_TRUE(StartServer(t, testing::WriteTrainServerConfig(t, "s", env, 2), "s", &srv).ok());
  const std::string ckpt = WriteCheckpoint(t, env);
  ASSERT_TRUE(StartAgent(t,
                         {"run", "--backend", "dds", "--checkpoint", ckpt, "--reset",
                          "--stochastic", "--discovery-timeout", "30"},
                         "run", &run)
                  .ok());
  // Running: episodes end (max_steps 40) while it drives.
  ASSERT_TRUE(testing::Eventually(30.0, [&] {
    return run.ReadLog().find("episode 2:") != std::string::npos;
  })) << run.ReadLog();
  run.Signal(SIGTERM);
  ExpectExitsOk(&run, 15, "run after SIGTERM");
  EXPECT_NE(run.ReadLog().find("stopped: stopped"), std::string::npos) << run.ReadLog();
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

}  // namespace
}  // namespace navsafe
