// Lockstep over DDS equals in-process stepping bit for bit: a real
// navsafe-server process and a client on loopback step N times with
// deterministic actions; an in-process VecEnv with the same seeds steps
// the same actions; observations, rewards, flags and state hashes agree.
// The batched path runs twice: over the DDS batch topics, and through the
// server's shared-memory lockstep channel.
#include <cmath>
#include <cstring>

#include "navsafe/common/vec_env.h"
#include "test_support.h"

namespace navsafe {
namespace {

using testing::ClientOpts;
using testing::MakeTestDds;
using testing::StartServer;
using testing::WriteServerConfig;

Action TestAction(int env, int step) {
  Action a;
  a.v_mps = 0.35 + 0.3 * std::sin(0.05 * step + env);
  a.w_radps = 0.45 * std::cos(0.07 * step + 2.0 * env);
  return a;
}

std::shared_ptr<Model> PaperModel() {
  auto m = std::make_shared<Model>();
  Status st = LoadModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt", m.get());
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m;
}

uint32_t Bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

void RunLockstep(const std::string& name, int k, bool batched, bool shm, int steps,
                 int threads = 2) {
  auto t = MakeTestDds(name);
  const std::string cfg = WriteServerConfig(
      t, "server",
      "num_envs: " + std::to_string(k) + "\nbase_seed: 7\nthreads: " + std::to_string(threads) +
          "\nstate_hash: true\n");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  std::unique_ptr<client::Client> c;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t), &c).ok());
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  std::vector<client::EnvRef> envs;
  for (int i = 0; i < k; ++i) envs.push_back({id, i});
  client::AttachOptions ao;
  ao.batched = batched;
  ao.shm = shm;
  Status st = c->Attach(envs, ao);
  ASSERT_TRUE(st.ok()) << st.ToString() << "\n" << srv.ReadLog();

  auto model = PaperModel();
  VecEnvOptions vo;
  vo.num_envs = k;
  vo.base_seed = 7;
  VecEnv ref(model, vo);
  ASSERT_TRUE(ref.ResetAll().ok());
  const int dim = ref.obs_dim();
  ASSERT_EQ(c->obs_dim(), dim);
  ASSERT_EQ(std::memcmp(c->obs(), ref.obs(), sizeof(float) * size_t(k * dim)), 0)
      << "first observations differ";

  std::vector<Action> actions(static_cast<size_t>(k));
  int episodes_ended = 0;
  for (int s = 0; s < steps; ++s) {
    for (int i = 0; i < k; ++i) actions[size_t(i)] = TestAction(i, s);
    st = c->Step(actions.data(), 10.0);
    ASSERT_TRUE(st.ok()) << "step " << s << ": " << st.ToString();
    ref.Step(actions.data());
    for (int i = 0; i < k; ++i) {
      const client::SlotResult& r = c->result(i);
      const StepInfo& info = ref.info(i);
      const msg::StepHeader& h = r.episode_ended ? r.final_header : r.header;
      ASSERT_EQ(r.episode_ended, info.done) << "env " << i << " step " << s;
      ASSERT_EQ(h.reward().total(), info.reward.total) << "env " << i << " step " << s;
      ASSERT_EQ(h.reward().progress(), info.reward.progress);
      ASSERT_EQ(h.applied_v_mps(), info.applied.v_mps);
      ASSERT_EQ(h.applied_w_radps(), info.applied.w_radps);
      ASSERT_EQ(h.action_source(), msg::ACTION_CLIENT);
      ASSERT_EQ(int(h.outcome()), int(info.outcome));
      ASSERT_EQ(h.truncated(), info.truncated);
      const float* got = c->obs() + size_t(i) * size_t(dim);
      const float* want = ref.obs() + size_t(i) * size_t(dim);
      for (int f = 0; f < dim; ++f) {
        ASSERT_EQ(Bits(got[f]), Bits(want[f])) << "env " << i << " step " << s << " float " << f;
      }
      ASSERT_EQ(r.header.state_hash(), ref.env(i).StateHash()) << "env " << i << " step " << s;
      if (info.done) {
        ++episodes_ended;
        ASSERT_EQ(std::memcmp(c->final_obs(i), ref.final_obs(i), sizeof(float) * size_t(dim)), 0);
        // The next episode's first observation follows at once.
        ASSERT_EQ(r.header.step(), 0u);
        ASSERT_GT(r.header.episode_id(), r.final_header.episode_id());
      } else {
        ASSERT_EQ(r.header.step(), h.step());
      }
    }
  }
  EXPECT_GT(episodes_ended, 0) << "the run should cross at least one episode end";

  // Counters: every action accepted and applied, nothing rejected.
  client::ServerInfo si;
  ASSERT_TRUE(testing::Eventually(3.0, [&] {
    return c->Server(id, &si) && si.status.counters().actions_applied() == uint64_t(k * steps);
  })) << si.status.counters().actions_applied();
  EXPECT_EQ(si.status.counters().actions_late(), 0u);
  EXPECT_EQ(si.status.counters().actions_foreign(), 0u);
  EXPECT_EQ(si.status.counters().actions_duplicate(), 0u);
  EXPECT_EQ(si.status.counters().action_timeouts(), 0u);
  // The path the rows took: the channel when asked for, else DDS.
  EXPECT_EQ(si.status.counters().shm_grants(), shm ? 1u : 0u);
  EXPECT_EQ(si.status.counters().shm_rejected(), 0u);
  EXPECT_EQ(si.status.counters().shm_fallbacks(), 0u);
  ASSERT_EQ(si.status.envs().size(), size_t(k));
  for (int i = 0; i < k; ++i) EXPECT_EQ(si.status.envs()[size_t(i)].shm(), shm) << "env " << i;
  EXPECT_FALSE(std::string(si.status.shm_segment().c_str()).empty());
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(LockstepTest, BatchedFourEnvsMatchInProcessBitForBit) {
  RunLockstep("batch4", 4, true, false, 600);
}

TEST(LockstepTest, SharedMemoryChannelMatchesInProcessBitForBit) {
  RunLockstep("shm4", 4, true, true, 600);
}

// A round that spans several channel messages (9 envs: messages of 4, 4
// and 1), stepped by one thread.
TEST(LockstepTest, SharedMemoryChannelWithOneThreadMatchesInProcessBitForBit) {
  RunLockstep("shm9", 9, true, true, 560, 1);
}

TEST(LockstepTest, PerEnvTopicsMatchInProcessBitForBit) {
  RunLockstep("single2", 2, false, false, 530);
}

}  // namespace
}  // namespace navsafe

namespace navsafe {
namespace {

// Two groups of slots in flight at once (SendActions/AwaitStep on subsets,
// through the shared-memory channel, the default where offered):
// every env still gets exactly its own action sequence, so each env matches
// the in-process env stepped alone (VecEnv::StepRange on its index).
TEST(LockstepTest, PipelinedGroupsMatchInProcess) {
  const int k = 4;
  auto t = MakeTestDds("pipeline");
  const std::string cfg =
      WriteServerConfig(t, "server", "num_envs: 4\nbase_seed: 3\nstate_hash: true\n");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  std::unique_ptr<client::Client> c;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t), &c).ok());
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty());
  ASSERT_TRUE(c->Attach({{id, 0}, {id, 1}, {id, 2}, {id, 3}}, client::AttachOptions()).ok());
  auto model = PaperModel();
  VecEnvOptions vo;
  vo.num_envs = k;
  vo.base_seed = 3;
  VecEnv ref(model, vo);
  ASSERT_TRUE(ref.ResetAll().ok());
  const std::vector<std::vector<int>> groups = {{0, 2}, {1, 3}};
  std::vector<Action> actions(static_cast<size_t>(k));
  std::vector<int> steps(static_cast<size_t>(k), 0);
  auto send = [&](const std::vector<int>& g) {
    for (int i : g) actions[size_t(i)] = TestAction(i, steps[size_t(i)]++);
    return c->SendActions(g, actions.data());
  };
  ASSERT_TRUE(send(groups[0]).ok());
  ASSERT_TRUE(send(groups[1]).ok());
  const int dim = ref.obs_dim();
  for (int round = 0; round < 150; ++round) {
    for (const auto& g : groups) {
      Status st = c->AwaitStep(g, 10.0);
      ASSERT_TRUE(st.ok()) << st.ToString();
      for (int i : g) {
        ref.StepRange(i, i + 1, actions.data());
        ASSERT_EQ(c->result(i).episode_ended, ref.info(i).done);
        ASSERT_EQ(std::memcmp(c->obs() + size_t(i) * dim, ref.obs() + size_t(i) * dim,
                              sizeof(float) * size_t(dim)),
                  0)
            << "env " << i << " round " << round;
        ASSERT_EQ(c->result(i).header.state_hash(), ref.env(i).StateHash());
      }
      ASSERT_TRUE(send(g).ok());
    }
  }
  for (const auto& g : groups) ASSERT_TRUE(c->AwaitStep(g, 10.0).ok());
  // The default attach took the shared-memory channel: groups in flight
  // there as well.
  client::ServerInfo si;
  EXPECT_TRUE(testing::Eventually(3.0, [&] {
    return c->Server(id, &si) && si.status.counters().shm_grants() == 1u;
  })) << si.status.counters().shm_grants();
  EXPECT_EQ(srv.Stop(5.0), 0);
}

}  // namespace
}  // namespace navsafe
