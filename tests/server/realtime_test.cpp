// Real-time mode and external planners: the example planner (a separate
// process speaking the topics alone) drives a real-time server; and the
// Fast DDS Discovery Server transport carries a lockstep episode.
#include <gtest/gtest.h>

#include <sstream>
#include <thread>

#include "test_support.h"

namespace navsafe {
namespace {

using testing::ClientOpts;
using testing::Eventually;
using testing::MakeTestDds;
using testing::StartServer;
using testing::WriteServerConfig;

int SummaryField(const std::string& log, const std::string& key) {
  const size_t s = log.find("summary:");
  if (s == std::string::npos) return -1;
  const size_t k = log.find(key + "=", s);
  if (k == std::string::npos) return -1;
  return std::atoi(log.c_str() + k + key.size() + 1);
}

TEST(RealtimeTest, PlannerDrivesARealTimeServerThroughTheTopics) {
  auto t = MakeTestDds("realtime");
  const std::string cfg = WriteServerConfig(
      t, "rt", "num_envs: 1\nmode: MODE_REALTIME\nrealtime_rate_hz: 50\ncommand_timeout_s: 0.3");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  std::unique_ptr<client::Client> obs;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t, "observer"), &obs).ok());
  const std::string id = testing::OnlyServerId(*obs);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::AttachOptions follow;
  follow.reset = false;
  follow.batched = false;
  ASSERT_TRUE(obs->Attach({{id, 0}}, follow).ok());

  // Without commands the robot is stopped (ACTION_STOP) and steps advance.
  uint64_t seq = 0;
  msg::StepHeader h;
  ASSERT_TRUE(obs->WaitObservation(0, 5.0, &seq, &h, nullptr).ok());
  const uint32_t first = h.step();
  ASSERT_TRUE(obs->WaitObservation(0, 5.0, &seq, &h, nullptr).ok());
  EXPECT_GT(h.step(), first);
  EXPECT_EQ(h.action_source(), msg::ACTION_STOP);

  // The planner joins the running episode (no reset) and drives it.
  server::ChildProcess planner;
  ASSERT_TRUE(
      planner
          .Start({NAVSAFE_PLANNER_EXE, "--no-reset", "--episodes", "0", "--steps", "60", "--domain",
                  std::to_string(t.domain), "--partition", t.partition, "--transport", "loopback"},
                 {}, t.dir + "/planner.log")
          .ok());
  bool driven = Eventually(20.0, [&] {
    if (!obs->WaitObservation(0, 1.0, &seq, &h, nullptr).ok()) return false;
    return h.action_source() == msg::ACTION_LATEST && h.applied_v_mps() > 0.0;
  });
  EXPECT_TRUE(driven) << planner.ReadLog();
  int code = -1;
  ASSERT_TRUE(planner.Wait(30.0, &code)) << planner.ReadLog();
  EXPECT_EQ(code, 0) << planner.ReadLog();
  EXPECT_EQ(SummaryField(planner.ReadLog(), "steps"), 60) << planner.ReadLog();

  // Its last command goes stale: the server stops the robot and counts it.
  bool stopped = Eventually(10.0, [&] {
    return obs->WaitObservation(0, 1.0, &seq, &h, nullptr).ok() &&
           h.action_source() == msg::ACTION_STOP;
  });
  EXPECT_TRUE(stopped);
  client::ServerInfo si;
  ASSERT_TRUE(Eventually(
      5.0, [&] { return obs->Server(id, &si) && si.status.counters().action_timeouts() >= 1; }));
  EXPECT_GE(si.status.counters().actions_applied(), 1u);
  EXPECT_EQ(si.status.mode(), msg::MODE_REALTIME);
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

// Two planners drive the two envs of one lockstep server. Each reads every
// env's observations; one used to answer another env's observation (nothing
// new for its own) with a RESET of its own env, aborting its running
// episode after a few steps (found by scripts/soak.sh).
TEST(RealtimeTest, PlannersOnEnvsOfOneServerDoNotAbortEachOthersEpisodes) {
  auto t = MakeTestDds("two-planners");
  const std::string cfg = WriteServerConfig(t, "ls", "num_envs: 2\nauto_reset: false");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  server::ChildProcess planners[2];
  for (int e = 0; e < 2; ++e) {
    ASSERT_TRUE(planners[e]
                    .Start({NAVSAFE_PLANNER_EXE, "--env-id", std::to_string(e), "--episodes", "2",
                            "--timeout", "30", "--domain", std::to_string(t.domain), "--partition",
                            t.partition, "--transport", "loopback"},
                           {}, t.dir + "/planner" + std::to_string(e) + ".log")
                    .ok());
  }
  for (server::ChildProcess& p : planners) {
    int code = -1;
    ASSERT_TRUE(p.Wait(80.0, &code)) << p.ReadLog();
    EXPECT_EQ(code, 0) << p.ReadLog();
    const std::string log = p.ReadLog();
    EXPECT_EQ(SummaryField(log, "episodes"), 2) << log;
    EXPECT_EQ(SummaryField(log, "aborted"), 0) << log;
  }
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(RealtimeTest, LockstepEpisodeOverTheDiscoveryServer) {
  auto t = MakeTestDds("discovery");
  const int port = 20000 + int(getpid() % 20000);
  const std::string locator = "127.0.0.1:" + std::to_string(port);
  server::ChildProcess ds;
  ASSERT_TRUE(ds.Start({"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p",
                        std::to_string(port)},
                       {}, t.dir + "/discovery.log")
                  .ok());
  const std::string cfg = WriteServerConfig(t, "ds", "num_envs: 1");
  server::ChildProcess srv;
  std::map<std::string, std::string> env = {{"NAVSAFE_DOMAIN_ID", std::to_string(t.domain)},
                                            {"NAVSAFE_PARTITION", t.partition},
                                            {"NAVSAFE_TRANSPORT", "discovery"},
                                            {"NAVSAFE_DISCOVERY_SERVER", locator},
                                            {"NAVSAFE_SERVER_ID", ""}};
  ASSERT_TRUE(srv.Start({NAVSAFE_SERVER_EXE, "--config", cfg}, env, t.dir + "/server.log").ok());
  server::ChildProcess planner;
  ASSERT_TRUE(
      planner
          .Start({NAVSAFE_PLANNER_EXE, "--episodes", "1", "--steps", "150", "--timeout", "30"}, env,
                 t.dir + "/planner.log")
          .ok());
  int code = -1;
  ASSERT_TRUE(planner.Wait(60.0, &code)) << planner.ReadLog();
  EXPECT_EQ(code, 0) << planner.ReadLog() << srv.ReadLog();
  const std::string log = planner.ReadLog();
  const int steps = SummaryField(log, "steps");
  const int episodes = SummaryField(log, "episodes");
  // 150 steps, or fewer if the one episode ended first.
  EXPECT_TRUE(steps == 150 || (episodes == 1 && steps > 0)) << log;
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
  ds.Kill();
}

}  // namespace
}  // namespace navsafe
