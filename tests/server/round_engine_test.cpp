// RoundEngine: the round logic without any transport. A recording transport
// stands in for DDS (what would be written, whether a peer can receive, the
// channel grants) and a manual clock for time, so rounds, timeouts,
// ownership, takeover, duplicates, held first observations, lost clients and
// real-time ticks are checked exactly, with no network and no sleeping.
#include "navsafe/server/round_engine.h"

#include <gtest/gtest.h>

#include <cstring>
#include <set>

#include "navsafe/common/vec_env.h"

namespace navsafe {
namespace server {
namespace {

const PeerId kAlice = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
const PeerId kBob = {9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9};
constexpr int64_t kS = 1000000000;

// One published row or event, as a transport would write it.
struct Sent {
  int env = -1;
  char kind = 'o';  // 'o' observation row, 's' start event, 'e' end event
  uint64_t episode = 0;
  uint32_t step = 0;
  msg::ActionSource source = msg::ACTION_NONE;
  msg::Outcome outcome = msg::OUTCOME_RUNNING;
  bool done = false;
  std::vector<float> obs;
};

class RecordingTransport : public RoundTransport {
 public:
  void PrepareOutput(int, EnvOutput* o) override { o->want_world = false; }
  void Publish(int env, EnvOutput& o) override {
    int r = 0;
    auto row = [&](int k) {
      Sent s;
      s.env = env;
      s.episode = o.header[k].episode_id();
      s.step = o.header[k].step();
      s.source = o.header[k].action_source();
      s.done = o.header[k].done();
      s.obs.assign(o.row(k), o.row(k) + o.dim);
      sent.push_back(s);
    };
    if (o.has_end) {
      if (o.rows > 0) row(r++);
      Sent e;
      e.env = env;
      e.kind = 'e';
      e.episode = o.end.episode_id();
      e.outcome = o.end.outcome();
      sent.push_back(e);
    }
    if (o.has_start) {
      Sent e;
      e.env = env;
      e.kind = 's';
      e.episode = o.start.episode_id();
      sent.push_back(e);
    }
    for (; r < o.rows; ++r) row(r);
  }
  bool CanReach(int, bool, const PeerId& p) override { return unreachable.count(p) == 0; }
  void Flush() override { ++flushes; }
  uint64_t GrantChannel(const PeerId& p) override {
    if (!channel_available) return 0;
    granted.push_back(p);
    return ++epoch;
  }
  void RevokeChannel(const char*) override { ++revoked; }
  bool KnowsPeer(const PeerId& p) override { return known.count(p) != 0; }
  void ForgetPeer(const PeerId& p) override { forgotten.push_back(p); }

  // Rows (not events) sent since the last Take(), for env `env` (-1: all).
  std::vector<Sent> Rows(int env = -1) const {
    std::vector<Sent> r;
    for (const Sent& s : sent)
      if (s.kind == 'o' && (env < 0 || s.env == env)) r.push_back(s);
    return r;
  }
  int Count(char kind) const {
    int n = 0;
    for (const Sent& s : sent) n += s.kind == kind;
    return n;
  }

  std::vector<Sent> sent;
  std::set<PeerId> unreachable;
  std::set<PeerId> known;
  std::vector<PeerId> forgotten, granted;
  bool channel_available = false;
  uint64_t epoch = 0;
  int revoked = 0;
  int flushes = 0;
};

std::shared_ptr<Model> MakeModel(int max_steps = 512) {
  config::EnvConfig cfg;
  cfg.mutable_world()->set_max_steps(max_steps);
  auto m = std::make_shared<Model>();
  Status st = BuildModel(cfg, "test", m.get());
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m;
}

class RoundEngineTest : public ::testing::Test {
 protected:
  void Make(int k, const EngineOptions& eo = EngineOptions(), bool auto_reset = false,
            int max_steps = 512) {
    HostOptions ho;
    ho.num_envs = k;
    ho.base_seed = 5;
    ho.auto_reset = auto_reset;
    ho.scenario_dir = std::string(NAVSAFE_SOURCE_DIR) + "/configs/scenarios";
    model_ = MakeModel(max_steps);
    engine_ = std::make_unique<RoundEngine>(model_, ho, eo, &t_, [this] { return now_; });
    ASSERT_TRUE(engine_->Init().ok());
    ASSERT_TRUE(engine_->Start().ok());
  }
  ControlResult Reset(const PeerId& who, std::vector<uint32_t> envs = {}, bool takeover = false,
                      const char* client = "alice") {
    ControlRequest c;
    c.command = msg::CONTROL_RESET;
    c.sender = who;
    c.client_id = client;
    c.env_ids = std::move(envs);
    c.takeover = takeover;
    c.reset.source = msg::RESET_STREAM;
    return engine_->Control(c);
  }
  ActionVerdict Act(const PeerId& who, int env, float v = 0.5f, float w = 0.1f) {
    ActionIn a;
    a.env = uint32_t(env);
    a.episode = engine_->host().episode_id(env);
    a.step = uint32_t(engine_->host().step(env));
    a.a.v_mps = v;
    a.a.w_radps = w;
    a.sender = who;
    return engine_->Offer(a);
  }

  RecordingTransport t_;
  int64_t now_ = 1000 * kS;
  std::shared_ptr<Model> model_;
  std::unique_ptr<RoundEngine> engine_;
};

TEST_F(RoundEngineTest, LockstepRoundStepsEnvsThatGotAnActionOnly) {
  Make(3);
  ASSERT_TRUE(Reset(kAlice).ok);
  EXPECT_EQ(t_.Count('s'), 3);
  EXPECT_EQ(t_.Rows().size(), 3u);
  t_.sent.clear();
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kAccepted);
  EXPECT_EQ(Act(kAlice, 2), ActionVerdict::kAccepted);
  engine_->FinishRound();
  const auto rows = t_.Rows();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].env, 0);
  EXPECT_EQ(rows[1].env, 2);
  for (const Sent& s : rows) {
    EXPECT_EQ(s.step, 1u);
    EXPECT_EQ(s.source, msg::ACTION_CLIENT);
  }
  EXPECT_EQ(engine_->host().step(1), 0);
  EXPECT_EQ(engine_->host().counters().actions_applied, 2u);
}

// The engine's rows are the in-process VecEnv's, bit for bit, for the
// same seeds and actions (the transports only copy them).
TEST_F(RoundEngineTest, RowsMatchVecEnvBitForBit) {
  Make(2, EngineOptions(), false, /*max_steps=*/40);
  ASSERT_TRUE(Reset(kAlice).ok);
  VecEnvOptions vo;
  vo.num_envs = 2;
  vo.base_seed = 5;
  VecEnv ref(model_, vo);
  ASSERT_TRUE(ref.ResetAll().ok());
  const size_t dim = size_t(ref.obs_dim());
  bool done = false;
  int steps = 0;
  for (int step = 0; !done; ++step) {
    const auto rows = t_.Rows();
    ASSERT_EQ(rows.size(), 2u) << "step " << step;
    for (int i = 0; i < 2; ++i) {
      const Sent& r = rows[size_t(i)];
      ASSERT_EQ(r.obs.size(), dim);
      const float* want = r.done ? ref.final_obs(i) : ref.obs() + size_t(i) * dim;
      ASSERT_EQ(std::memcmp(r.obs.data(), want, sizeof(float) * dim), 0)
          << "env " << i << " step " << step;
      done = done || r.done;
    }
    if (done) break;
    t_.sent.clear();
    Action acts[2];
    for (int i = 0; i < 2; ++i) {
      acts[i].v_mps = 0.3f + 0.1f * float(i);
      acts[i].w_radps = 0.05f * float(step % 5) - 0.1f;
      ASSERT_EQ(Act(kAlice, i, acts[i].v_mps, acts[i].w_radps), ActionVerdict::kAccepted);
    }
    engine_->FinishRound();
    ref.Step(acts);
    ++steps;
  }
  EXPECT_GT(steps, 5);
}

TEST_F(RoundEngineTest, DuplicateLateAndForeignActionsAreCountedNotApplied) {
  Make(1);
  ASSERT_TRUE(Reset(kAlice).ok);
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kAccepted);
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kDuplicate);
  EXPECT_EQ(Act(kBob, 0), ActionVerdict::kForeign);
  engine_->FinishRound();
  EXPECT_EQ(engine_->host().step(0), 1);
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kAccepted);
  engine_->FinishRound();
  EXPECT_EQ(engine_->host().step(0), 2);
  // An answer to step 0 after step 1 was answered: late.
  ActionIn a;
  a.env = 0;
  a.episode = engine_->host().episode_id(0);
  a.step = 0;
  a.sender = kAlice;
  EXPECT_EQ(engine_->Offer(a), ActionVerdict::kLate);
  a.env = 7;  // no such env
  EXPECT_EQ(engine_->Offer(a), ActionVerdict::kMalformed);
  t_.sent.clear();
  engine_->FinishRound();
  EXPECT_TRUE(t_.Rows().empty());
  const HostCounters& c = engine_->host().counters();
  EXPECT_EQ(c.actions_duplicate, 1u);
  EXPECT_EQ(c.actions_foreign, 1u);
  EXPECT_EQ(c.actions_late, 1u);
  EXPECT_EQ(c.actions_malformed, 1u);
  EXPECT_EQ(c.actions_applied, 2u);
}

TEST_F(RoundEngineTest, OwnershipTakeoverAndItsRefusal) {
  EngineOptions eo;
  Make(2, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  ControlResult r = Reset(kBob, {1}, false, "bob");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("env 1 is owned by client 'alice'"), std::string::npos) << r.error;
  EXPECT_EQ(engine_->host().owner(1).prefix, kAlice);
  r = Reset(kBob, {1}, true, "bob");
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_EQ(engine_->host().owner(1).prefix, kBob);
  EXPECT_EQ(engine_->host().owner(0).prefix, kAlice);
  EXPECT_EQ(engine_->counters().takeovers, 1u);
  // Alice's actions for env 1 are now foreign.
  EXPECT_EQ(Act(kAlice, 1), ActionVerdict::kForeign);

  eo.allow_takeover = false;
  Make(2, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  r = Reset(kBob, {0}, true, "bob");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("refuses takeover"), std::string::npos) << r.error;
  EXPECT_EQ(engine_->host().owner(0).prefix, kAlice);
}

TEST_F(RoundEngineTest, ControlsNameBadEnvIdsAndOthersEpisodes) {
  Make(2);
  ControlResult r = Reset(kAlice, {2});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "env id 2 is out of [0, 2)");
  r = Reset(kAlice, {1, 1});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "env id 1 is listed twice");
  ASSERT_TRUE(Reset(kAlice).ok);
  // A keep_owner (scheduling) reset may not cut another client's episode.
  ControlRequest c;
  c.command = msg::CONTROL_RESET;
  c.keep_owner = true;
  c.sender = kBob;
  c.client_id = "bob";
  r = engine_->Control(c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("is running an episode of client 'alice'"), std::string::npos);
  // Nor set its curriculum stage.
  c.command = msg::CONTROL_SET_STAGE;
  c.keep_owner = false;
  r = engine_->Control(c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("only its owner sets its curriculum stage"), std::string::npos);
  // Release gives the envs back: anyone may then reset them.
  c.command = msg::CONTROL_RELEASE;
  c.sender = kAlice;
  EXPECT_TRUE(engine_->Control(c).ok);
  EXPECT_FALSE(engine_->host().owner(0).set);
  EXPECT_TRUE(Reset(kBob, {}, false, "bob").ok);
}

TEST_F(RoundEngineTest, ResetOfARunningEpisodeEndsItAsAborted) {
  Make(1);
  ASSERT_TRUE(Reset(kAlice).ok);
  const uint64_t first = engine_->host().episode_id(0);
  t_.sent.clear();
  ASSERT_TRUE(Reset(kAlice).ok);
  ASSERT_EQ(t_.sent.size(), 4u);  // final row, end, start, first row
  EXPECT_EQ(t_.sent[0].kind, 'o');
  EXPECT_EQ(t_.sent[1].kind, 'e');
  EXPECT_EQ(t_.sent[1].episode, first);
  EXPECT_EQ(t_.sent[1].outcome, msg::OUTCOME_ABORTED);
  EXPECT_EQ(t_.sent[2].kind, 's');
  EXPECT_GT(t_.sent[2].episode, first);
  EXPECT_EQ(t_.sent[3].step, 0u);
}

TEST_F(RoundEngineTest, TimeoutHoldStepsWithThePreviousCommand) {
  EngineOptions eo;
  eo.action_timeout_s = 1.0;
  eo.timeout_policy = TimeoutPolicy::kHold;
  Make(1, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  EXPECT_EQ(engine_->NextDeadline(now_), now_ + 1 * kS);
  t_.sent.clear();
  now_ += kS / 2;
  engine_->FinishRound();
  EXPECT_TRUE(t_.Rows().empty());  // not yet
  now_ += kS;
  engine_->FinishRound();
  const auto rows = t_.Rows();
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].source, msg::ACTION_HOLD);
  EXPECT_EQ(rows[0].step, 1u);
  EXPECT_EQ(engine_->host().counters().action_timeouts, 1u);
}

TEST_F(RoundEngineTest, TimeoutStopAndAbortPolicies) {
  EngineOptions eo;
  eo.action_timeout_s = 1.0;
  eo.timeout_policy = TimeoutPolicy::kStop;
  Make(1, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  t_.sent.clear();
  now_ += 2 * kS;
  engine_->FinishRound();
  ASSERT_EQ(t_.Rows().size(), 1u);
  EXPECT_EQ(t_.Rows()[0].source, msg::ACTION_STOP);

  eo.timeout_policy = TimeoutPolicy::kAbort;
  Make(1, eo, /*auto_reset=*/true);
  ASSERT_TRUE(Reset(kAlice).ok);
  const uint64_t first = engine_->host().episode_id(0);
  t_.sent.clear();
  now_ += 2 * kS;
  engine_->FinishRound();
  EXPECT_EQ(t_.Count('e'), 1);
  EXPECT_EQ(t_.sent[1].outcome, msg::OUTCOME_ABORTED);
  EXPECT_EQ(t_.Count('s'), 1);  // auto_reset: the next episode
  EXPECT_GT(engine_->host().episode_id(0), first);
  EXPECT_EQ(engine_->host().phase(0), msg::PHASE_RUNNING);
}

TEST_F(RoundEngineTest, FirstObservationWaitsUntilItsRequesterCanReceiveIt) {
  EngineOptions eo;
  eo.match_wait_s = 5.0;
  eo.action_timeout_s = 1.0;
  Make(1, eo);
  t_.unreachable.insert(kAlice);
  ASSERT_TRUE(Reset(kAlice).ok);
  EXPECT_TRUE(t_.sent.empty());
  EXPECT_TRUE(engine_->held(0));
  // Held: no timeout runs for an observation nobody could answer.
  now_ += 2 * kS;
  engine_->FinishRound();
  EXPECT_TRUE(t_.sent.empty());
  EXPECT_EQ(engine_->host().counters().action_timeouts, 0u);
  t_.unreachable.clear();
  engine_->RecheckHeld();
  EXPECT_FALSE(engine_->held(0));
  EXPECT_EQ(t_.Rows().size(), 1u);
  EXPECT_EQ(t_.Count('s'), 1);

  // Never reachable: published once match_wait_s has passed.
  eo.action_timeout_s = 0.0;
  Make(1, eo);
  t_.sent.clear();
  t_.unreachable.insert(kAlice);
  ASSERT_TRUE(Reset(kAlice).ok);
  EXPECT_EQ(engine_->NextDeadline(now_), now_ + 5 * kS);
  now_ += 6 * kS;
  engine_->FinishRound();
  EXPECT_EQ(t_.Rows().size(), 1u);
}

TEST_F(RoundEngineTest, LostOwnerWaitsForItsGraceAndKeepsEnvsIfAlive) {
  EngineOptions eo;
  eo.client_lost_grace_s = 2.0;
  eo.lost_policy = LostPolicy::kPause;
  Make(2, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  engine_->PeerLost(kAlice);
  EXPECT_EQ(engine_->NextDeadline(now_), now_ + 2 * kS);
  now_ += kS;
  // A sign of life within the grace (here: an action) keeps it.
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kAccepted);
  EXPECT_EQ(engine_->counters().lost_deferred, 1u);
  now_ += 5 * kS;
  engine_->FinishRound();
  EXPECT_EQ(engine_->host().owner(0).prefix, kAlice);
  EXPECT_EQ(engine_->counters().clients_lost, 0u);
  // Reported gone again and silent: its envs pause, ownerless.
  engine_->PeerLost(kAlice);
  now_ += 3 * kS;
  engine_->FinishRound();
  for (int i = 0; i < 2; ++i) {
    EXPECT_FALSE(engine_->host().owner(i).set);
    EXPECT_EQ(engine_->host().phase(i), msg::PHASE_PAUSED);
  }
  EXPECT_EQ(engine_->counters().clients_lost, 1u);
  ASSERT_EQ(t_.forgotten.size(), 1u);
  EXPECT_EQ(t_.forgotten[0], kAlice);
  // Any client may resume a paused env; it re-emits the observation.
  t_.sent.clear();
  ControlRequest c;
  c.command = msg::CONTROL_RESUME;
  c.sender = kBob;
  c.client_id = "bob";
  c.env_ids = {1};
  ASSERT_TRUE(engine_->Control(c).ok);
  EXPECT_EQ(engine_->host().owner(1).prefix, kBob);
  EXPECT_EQ(t_.Rows(1).size(), 1u);
}

TEST_F(RoundEngineTest, LostOwnerUnderResetPolicyEndsItsEpisodes) {
  EngineOptions eo;
  eo.client_lost_grace_s = 0.0;
  eo.lost_policy = LostPolicy::kReset;
  Make(1, eo);
  ASSERT_TRUE(Reset(kAlice).ok);
  t_.sent.clear();
  engine_->PeerLost(kAlice);
  EXPECT_EQ(t_.Count('e'), 1);
  EXPECT_EQ(engine_->host().phase(0), msg::PHASE_IDLE);
  EXPECT_EQ(engine_->counters().clients_lost, 1u);
  // A peer that owns nothing and that the transport does not know: nothing.
  engine_->PeerLost(kBob);
  EXPECT_EQ(engine_->counters().clients_lost, 1u);
  EXPECT_EQ(t_.forgotten.size(), 1u);
}

TEST_F(RoundEngineTest, ChannelHasOneHolderAndEndsWithIt) {
  EngineOptions eo;
  eo.client_lost_grace_s = 0.0;
  Make(2, eo);
  t_.channel_available = true;
  ControlRequest c;
  c.command = msg::CONTROL_RESET;
  c.sender = kAlice;
  c.client_id = "alice";
  c.env_ids = {0};
  c.batched = true;
  c.channel = true;
  ControlResult r = engine_->Control(c);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.channel_epoch, 1u);
  EXPECT_TRUE(engine_->on_channel(0));
  EXPECT_FALSE(engine_->on_channel(1));
  // Bob gets env 1 over the batch topics, not the channel Alice drives.
  c.sender = kBob;
  c.client_id = "bob";
  c.env_ids = {1};
  r = engine_->Control(c);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.channel_epoch, 0u);
  EXPECT_FALSE(engine_->on_channel(1));
  EXPECT_EQ(t_.granted.size(), 1u);
  engine_->PeerLost(kAlice);
  EXPECT_EQ(t_.revoked, 1);
  EXPECT_EQ(engine_->channel_epoch(), 0u);
  EXPECT_FALSE(engine_->on_channel(0));
}

TEST_F(RoundEngineTest, RealTimeTicksStepWithTheLatestCommandThenStop) {
  EngineOptions eo;
  eo.realtime = true;
  eo.realtime_rate_hz = 10.0;
  eo.command_timeout_s = 0.5;
  Make(2, eo);  // autostart: every env starts at Start()
  EXPECT_EQ(t_.Count('s'), 2);
  EXPECT_DOUBLE_EQ(engine_->tick_hz(), 10.0);
  t_.sent.clear();
  ControlRequest c;
  c.command = msg::CONTROL_RESUME;  // takes ownership of the running envs
  c.sender = kAlice;
  c.client_id = "alice";
  c.env_ids = {0};
  ASSERT_TRUE(engine_->Control(c).ok);
  t_.sent.clear();
  EXPECT_EQ(Act(kAlice, 0), ActionVerdict::kAccepted);
  engine_->FinishRound();  // before the tick: nothing steps
  EXPECT_TRUE(t_.Rows().empty());
  EXPECT_EQ(engine_->NextDeadline(now_), now_ + kS / 10);
  now_ += kS / 10;
  engine_->FinishRound();
  auto rows = t_.Rows();
  ASSERT_EQ(rows.size(), 2u);  // every running env steps on a tick
  EXPECT_EQ(rows[0].source, msg::ACTION_LATEST);
  EXPECT_EQ(rows[1].source, msg::ACTION_STOP);  // no command ever
  // The command goes stale: stops, counted once.
  for (int k = 0; k < 8; ++k) {
    t_.sent.clear();
    now_ += kS / 10;
    engine_->FinishRound();
  }
  rows = t_.Rows(0);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].source, msg::ACTION_STOP);
  EXPECT_EQ(engine_->host().counters().action_timeouts, 1u);
}

TEST_F(RoundEngineTest, ShutdownEndsRunningAndPausedEpisodes) {
  Make(3);
  ASSERT_TRUE(Reset(kAlice, {0, 1}).ok);
  ControlRequest c;
  c.command = msg::CONTROL_PAUSE;
  c.sender = kAlice;
  c.client_id = "alice";
  c.env_ids = {1};
  ASSERT_TRUE(engine_->Control(c).ok);
  t_.sent.clear();
  EXPECT_EQ(engine_->Shutdown(), 2);
  EXPECT_EQ(t_.Count('e'), 2);
  for (const Sent& s : t_.sent) {
    if (s.kind == 'e') {
      EXPECT_EQ(s.outcome, msg::OUTCOME_ABORTED);
    }
  }
}

}  // namespace
}  // namespace server
}  // namespace navsafe
