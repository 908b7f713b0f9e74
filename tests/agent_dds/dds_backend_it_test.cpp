// DdsBackend against real navsafe-server processes on loopback: the same
// rollouts as the in-process backend for the same seed (server stream with
// one server, backend seeding across two), and a server killed in the
// middle of training whose envs leave the batch and rejoin after a restart.
#include "navsafe/agent/dds_backend.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <atomic>

#include <chrono>
#include <cstring>
#include <thread>

#include "agent_dds_support.h"
#include "navsafe/agent/backend.h"
#include "navsafe/agent/trainer.h"
#include "navsafe/client/client.h"
#include "navsafe/common/rng.h"

namespace navsafe {
namespace {

using agent::DdsBackend;
using agent::DdsBackendOptions;
using agent::DdsSeeding;
using agent::EnvStepResult;
using agent::InProcessBackend;
using testing::MakeTestDds;
using testing::StartServer;
using testing::TestDds;

DdsBackendOptions Options(const TestDds& t) {
  DdsBackendOptions o;
  o.dds = testing::ClientOpts(t).dds;
  o.discovery_timeout_s = 20.0;
  o.attach_timeout_s = 20.0;
  o.step_timeout_s = 10.0;
  return o;
}

std::shared_ptr<Model> LoadTestModel(const std::string& env_path) {
  auto m = std::make_shared<Model>();
  const Status st = LoadModel(env_path, m.get());
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m;
}

// Steps both backends with the same pseudo-random actions and requires
// identical observations, rewards, episode ends and final observations.
void ExpectSameRollouts(agent::EnvBackend* a, agent::EnvBackend* b, int steps, int* episodes) {
  ASSERT_EQ(a->num_envs(), b->num_envs());
  const int n = a->num_envs(), d = a->layout().size;
  ASSERT_EQ(d, b->layout().size);
  ASSERT_TRUE(a->Reset().ok());
  ASSERT_TRUE(b->Reset().ok());
  ASSERT_EQ(std::memcmp(a->obs(), b->obs(), sizeof(float) * n * d), 0) << "first observations";
  Rng rng(123);
  const agent::ActionBox box = a->action_box();
  std::vector<Action> act(static_cast<size_t>(n));
  *episodes = 0;
  for (int t = 0; t < steps; ++t) {
    for (auto& x : act) {
      x.v_mps = rng.Uniform(box.v_min_mps, box.v_max_mps);
      x.w_radps = rng.Uniform(box.w_min_radps, box.w_max_radps);
    }
    ASSERT_TRUE(a->Step(act.data()).ok());
    const Status st = b->Step(act.data());
    ASSERT_TRUE(st.ok()) << st.ToString();
    for (int i = 0; i < n; ++i) {
      const EnvStepResult& ra = a->result(i);
      const EnvStepResult& rb = b->result(i);
      ASSERT_EQ(ra.done, rb.done) << "step " << t << " env " << i;
      ASSERT_EQ(ra.truncated, rb.truncated) << "step " << t << " env " << i;
      ASSERT_EQ(int(ra.outcome), int(rb.outcome)) << "step " << t << " env " << i;
      ASSERT_TRUE(rb.valid);
      ASSERT_EQ(ra.reward.total, rb.reward.total) << "step " << t << " env " << i;
      ASSERT_EQ(ra.reward.progress, rb.reward.progress);
      ASSERT_EQ(ra.reward.collision, rb.reward.collision);
      ASSERT_EQ(ra.reward.arrival, rb.reward.arrival);
      ASSERT_EQ(ra.applied_v_mps, rb.applied_v_mps);
      if (ra.done) {
        ++*episodes;
        ASSERT_EQ(std::memcmp(a->final_obs(i), b->final_obs(i), sizeof(float) * d), 0)
            << "final observation, step " << t << " env " << i;
      }
    }
    ASSERT_EQ(std::memcmp(a->obs(), b->obs(), sizeof(float) * n * d), 0) << "step " << t;
  }
}

// The shared-memory channel grants that server `id` has made, from a
// heartbeat published after the call (a client of our own reads them).
uint64_t ShmGrants(const TestDds& t, const std::string& id) {
  std::unique_ptr<client::Client> c;
  if (!client::Client::Create(testing::ClientOpts(t, "grants"), &c).ok()) return ~0ull;
  client::ServerInfo si;
  if (!testing::Eventually(10.0, [&] { return c->Server(id, &si); })) return ~0ull;
  const uint64_t seen = si.status.heartbeat_seq();
  if (!testing::Eventually(
          10.0, [&] { return c->Server(id, &si) && si.status.heartbeat_seq() > seen; })) {
    return ~0ull;
  }
  return si.status.counters().shm_grants();
}

// One server with 4 envs and base seed 7 is VecEnv(4, 7): its own stream.
// With DdsBackendOptions.shm off (as NAVSAFE_SHM=0 sets it), over DDS alone:
// the server grants no channel.
TEST(DdsBackendTest, ServerStreamGivesTheInProcessRollouts) {
  auto t = MakeTestDds("same1");
  const std::string env = testing::WriteEnvConfig(t, "env", 60);
  server::ChildProcess srv;
  ASSERT_TRUE(
      StartServer(t, testing::WriteTrainServerConfig(t, "s", env, 4, "base_seed: 7"), "s", &srv)
          .ok());
  auto model = LoadTestModel(env);
  VecEnvOptions vo;
  vo.num_envs = 4;
  vo.base_seed = 7;
  InProcessBackend local(model, vo, nullptr);
  DdsBackendOptions o = Options(t);
  o.seeding = DdsSeeding::kServerStream;
  o.shm = false;
  std::unique_ptr<DdsBackend> remote;
  const Status st = DdsBackend::Create(o, model, &remote);
  ASSERT_TRUE(st.ok()) << st.ToString();
  int episodes = 0;
  ExpectSameRollouts(&local, remote.get(), 200, &episodes);
  EXPECT_GE(episodes, 4);  // every env timed out at least once (max_steps 60)
  EXPECT_EQ(remote->stats().invalid_transitions, 0);
  ASSERT_EQ(remote->servers().size(), 1u);
  EXPECT_EQ(ShmGrants(t, remote->servers()[0].first), 0u);
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

// Backend seeding: two servers × 2 envs (whatever their own seeds) are
// VecEnv(4, base_seed) — slot j's episodes are the in-process env j's.
// With the default options, through each server's shared-memory channel.
TEST(DdsBackendTest, BackendSeedingAcrossTwoServersGivesTheInProcessRollouts) {
  auto t = MakeTestDds("same2");
  const std::string env = testing::WriteEnvConfig(t, "env", 60);
  server::ChildProcess a, b;
  ASSERT_TRUE(
      StartServer(t, testing::WriteTrainServerConfig(t, "a", env, 2, "base_seed: 1"), "a", &a)
          .ok());
  ASSERT_TRUE(
      StartServer(t, testing::WriteTrainServerConfig(t, "b", env, 2, "base_seed: 1"), "b", &b)
          .ok());
  auto model = LoadTestModel(env);
  VecEnvOptions vo;
  vo.num_envs = 4;
  vo.base_seed = 11;
  InProcessBackend local(model, vo, nullptr);
  DdsBackendOptions o = Options(t);
  o.num_servers = 2;
  o.seeding = DdsSeeding::kBackend;
  o.base_seed = 11;
  std::unique_ptr<DdsBackend> remote;
  const Status st = DdsBackend::Create(o, model, &remote);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_EQ(remote->servers().size(), 2u);
  int episodes = 0;
  ExpectSameRollouts(&local, remote.get(), 200, &episodes);
  EXPECT_GE(episodes, 4);
  EXPECT_EQ(remote->stats().reseeds, episodes);
  for (const auto& sv : remote->servers()) {
    const uint64_t grants = ShmGrants(t, sv.first);
    EXPECT_GE(grants, 1u) << sv.first;
    EXPECT_NE(grants, ~0ull) << sv.first << ": no heartbeat";
  }
  EXPECT_EQ(a.Stop(5.0), 0) << a.ReadLog();
  EXPECT_EQ(b.Stop(5.0), 0) << b.ReadLog();
}

// The learner's env config must be the servers': another profile is refused
// at Create, and a reward term the run's variant does not have fails Step.
TEST(DdsBackendTest, MismatchedServersAreRefused) {
  auto t = MakeTestDds("mismatch");
  const std::string env = testing::WriteEnvConfig(t, "env", 60);
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, testing::WriteTrainServerConfig(t, "s", env, 2), "s", &srv).ok());
  {
    auto other = LoadTestModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/table1.pbtxt");
    std::unique_ptr<DdsBackend> remote;
    const Status st = DdsBackend::Create(Options(t), other, &remote);
    EXPECT_EQ(st.code(), Status::kInvalidArgument);
    EXPECT_NE(st.message().find("profile"), std::string::npos) << st.message();
  }
  {
    // A dz learner (REWARD_DYNAMIC) against a server whose env config
    // computes R_static (the learner also checks the reward terms it gets,
    // for a server that reports otherwise).
    config::EnvConfig ec = LoadTestModel(env)->cfg;
    ec.mutable_reward()->set_variant(config::REWARD_STATIC);
    // Wide zones that humans may spawn around the robot: the static-zone
    // term comes within a few steps.
    for (auto& k : *ec.mutable_pedestrians()->mutable_classes()) k.set_static_zone_m(8.0);
    ec.mutable_scenario()->set_spawn_clearance_factor(0.0);
    std::string text;
    google::protobuf::TextFormat::PrintToString(ec, &text);
    const std::string sz_env = t.dir + "/env_sz.pbtxt";
    std::ofstream(sz_env) << text;
    server::ChildProcess sz;
    TestDds t2 = t;
    t2.partition = t.partition + "-sz";
    ASSERT_TRUE(
        StartServer(t2, testing::WriteTrainServerConfig(t2, "sz", sz_env, 4), "sz", &sz).ok());
    auto learner = std::make_shared<Model>(*LoadTestModel(env));
    learner->cfg.mutable_reward()->set_variant(config::REWARD_DYNAMIC);
    std::unique_ptr<DdsBackend> remote;
    // Its env fingerprint differs: refused before any step, the differing
    // fields named (the server's value first).
    Status st = DdsBackend::Create(Options(t2), learner, &remote);
    if (st.ok()) st = remote->Reset();
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("reward.variant: REWARD_STATIC vs REWARD_DYNAMIC"),
              std::string::npos)
        << st.message();
    EXPECT_NE(st.message().find("spawn_clearance_factor"), std::string::npos) << st.message();
    EXPECT_EQ(sz.Stop(5.0), 0);
  }
  EXPECT_EQ(srv.Stop(5.0), 0);
}

// Training over two servers; one is killed after the second update: the
// trainer keeps updating with the other's envs (the lost slots are invalid),
// and after the server is restarted under its id its envs rejoin.
TEST(DdsBackendTest, ServerKilledMidTrainingLeavesAndRejoins) {
  auto t = MakeTestDds("kill");
  const std::string env = testing::WriteEnvConfig(t, "env", 100);
  const std::string ida = "kill-a-" + std::to_string(getpid());
  const std::string idb = "kill-b-" + std::to_string(getpid());
  const std::string cfg_a =
      testing::WriteTrainServerConfig(t, "a", env, 2, "server_id: \"" + ida + "\"");
  const std::string cfg_b =
      testing::WriteTrainServerConfig(t, "b", env, 2, "server_id: \"" + idb + "\"");
  server::ChildProcess a, b, b2;
  ASSERT_TRUE(StartServer(t, cfg_a, "a", &a).ok());
  ASSERT_TRUE(StartServer(t, cfg_b, "b", &b).ok());
  auto model = LoadTestModel(env);
  DdsBackendOptions o = Options(t);
  o.server_ids = {ida, idb};
  o.step_timeout_s = 4.0;
  o.rejoin_poll_s = 0.2;
  std::unique_ptr<DdsBackend> backend;
  Status st = DdsBackend::Create(o, model, &backend);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_EQ(backend->num_envs(), 4);

  agent::TrainerOptions to;
  to.agent = testing::TinyAgent(4);
  config::EnvConfig ec = model->cfg;
  agent::ApplyVariant(to.agent.variant(), &to.agent, &ec);
  to.env = ec;
  to.progress = false;
  agent::Trainer trainer(to, backend.get(), nullptr);
  ASSERT_TRUE(trainer.Init().ok());

  enum Phase { kBoth, kKilled, kRestarted, kBack } phase = kBoth;
  int updates_alone = 0, updates_back = 0;
  int64_t invalid_alone = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (phase != kBack || updates_back < 3) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "phase " << phase;
    agent::UpdateLog log;
    st = trainer.RunUpdate(&log);
    ASSERT_TRUE(st.ok()) << st.ToString();
    switch (phase) {
      case kBoth:
        EXPECT_EQ(log.invalid_transitions, 0);
        if (trainer.updates() == 2) {
          b.Kill();
          phase = kKilled;
        }
        break;
      case kKilled:
        if (backend->active_envs() == 2) {
          ++updates_alone;
          invalid_alone += log.invalid_transitions;
          if (updates_alone == 3) {
            ASSERT_TRUE(StartServer(t, cfg_b, "b2", &b2).ok());
            phase = kRestarted;
          }
        }
        break;
      case kRestarted:
        if (backend->active_envs() == 4) phase = kBack;
        break;
      case kBack:
        ++updates_back;
        if (updates_back > 1) {
          EXPECT_EQ(log.invalid_transitions, 0);
        }
        break;
    }
  }
  // Two slots × 16 steps each update while b was away: all invalid.
  EXPECT_GE(invalid_alone, 3 * 2 * 16);
  EXPECT_EQ(backend->stats().server_losses, 1);
  EXPECT_EQ(backend->stats().rejoins, 1);
  EXPECT_EQ(a.Stop(5.0), 0) << a.ReadLog();
  EXPECT_EQ(b2.Stop(5.0), 0) << b2.ReadLog();
}

// With every server gone Step() waits for one to come back instead of
// returning rollouts of invalid steps at full speed.
TEST(DdsBackendTest, StepWaitsWhenEveryServerIsGone) {
  auto t = MakeTestDds("alllost");
  const std::string env = testing::WriteEnvConfig(t, "env", 100);
  const std::string id = "alllost-" + std::to_string(getpid());
  const std::string cfg =
      testing::WriteTrainServerConfig(t, "s", env, 2, "server_id: \"" + id + "\"");
  server::ChildProcess s1, s2;
  ASSERT_TRUE(StartServer(t, cfg, "s1", &s1).ok());
  auto model = LoadTestModel(env);
  DdsBackendOptions o = Options(t);
  o.server_ids = {id};
  o.step_timeout_s = 4.0;
  o.rejoin_poll_s = 0.1;
  o.all_lost_timeout_s = 30.0;  // a server that never returns fails the test, not hangs it
  std::unique_ptr<DdsBackend> backend;
  Status st = DdsBackend::Create(o, model, &backend);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_TRUE(backend->Reset().ok());
  std::vector<Action> act(2, Action{0.2, 0.0});
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(backend->Step(act.data()).ok());
  s1.Kill();
  // The restart comes while Step() waits. A child dies with the thread that
  // started it (PR_SET_PDEATHSIG): this thread lives until the test ends.
  std::atomic<bool> finished{false};
  std::thread restart([&] {
    std::this_thread::sleep_for(std::chrono::seconds(2));
    EXPECT_TRUE(StartServer(t, cfg, "s2", &s2).ok());
    while (!finished) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  });
  struct Joiner {
    std::atomic<bool>* finished;
    std::thread* thread;
    ~Joiner() {
      *finished = true;
      thread->join();
    }
  } joiner{&finished, &restart};
  const auto t0 = std::chrono::steady_clock::now();
  st = backend->Step(act.data());
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(st.ok()) << st.ToString() << "\n" << s2.ReadLog();
  EXPECT_GE(waited, 2.0);
  EXPECT_EQ(backend->active_envs(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(backend->result(i).done);
    EXPECT_TRUE(backend->result(i).truncated);
    EXPECT_FALSE(backend->result(i).valid);
    EXPECT_EQ(backend->result(i).outcome, Outcome::kAborted);
  }
  EXPECT_EQ(backend->stats().server_losses, 1);
  EXPECT_EQ(backend->stats().rejoins, 1);
  ASSERT_TRUE(backend->Step(act.data()).ok());
  EXPECT_TRUE(backend->result(0).valid);
  EXPECT_EQ(s2.Stop(5.0), 0) << s2.ReadLog();
}

}  // namespace
}  // namespace navsafe
