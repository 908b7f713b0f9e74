// EnvHost: the protocol state machine around the envs (no DDS, no threads).
#include "navsafe/server/env_host.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "navsafe/common/scenario.h"
#include "navsafe/common/vec_env.h"

namespace navsafe {
namespace server {
namespace {

const PeerId kAlice = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
const PeerId kBob = {9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9};

std::shared_ptr<Model> MakeModel(int max_steps = 512) {
  config::EnvConfig cfg;
  cfg.mutable_world()->set_max_steps(max_steps);
  auto m = std::make_shared<Model>();
  Status st = BuildModel(cfg, "test", m.get());
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m;
}

HostOptions Options(int k) {
  HostOptions o;
  o.num_envs = k;
  o.base_seed = 5;
  o.scenario_dir = std::string(NAVSAFE_SOURCE_DIR) + "/configs/scenarios";
  return o;
}

Owner OwnerOf(const PeerId& p) {
  Owner o;
  o.set = true;
  o.prefix = p;
  o.client_id = "alice";
  return o;
}

class EnvHostTest : public ::testing::Test {
 protected:
  void SetUp() override { Make(MakeModel(), Options(2)); }
  void Make(std::shared_ptr<Model> m, const HostOptions& o) {
    model_ = m;
    host_ = std::make_unique<EnvHost>(model_, o);
    ASSERT_TRUE(host_->Init().ok());
    out_.assign(size_t(o.num_envs), EnvOutput());
  }
  // One env, owned by Alice, its next output with world states.
  void MakeOwnedWithWorld(std::shared_ptr<Model> m, const HostOptions& o) {
    Make(m, o);
    host_->SetOwner(0, OwnerOf(kAlice));
    out_[0].Clear();
    out_[0].want_world = true;
  }
  void ResetAll() {
    for (int i = 0; i < host_->num_envs(); ++i) {
      host_->SetOwner(i, OwnerOf(kAlice));
      out_[size_t(i)].Clear();
      ASSERT_TRUE(host_->Reset(i, ResetRequest(), &out_[size_t(i)]).ok());
    }
  }
  std::shared_ptr<Model> model_;
  std::unique_ptr<EnvHost> host_;
  std::vector<EnvOutput> out_;
};

TEST_F(EnvHostTest, StreamResetsReproduceVecEnvSeedsAndEpisodeIds) {
  Make(MakeModel(), Options(3));
  ResetAll();
  VecEnvOptions vo;
  vo.num_envs = 3;
  vo.base_seed = 5;
  VecEnv ref(model_, vo);
  ASSERT_TRUE(ref.ResetAll().ok());
  for (int i = 0; i < 3; ++i) {
    const EnvOutput& o = out_[size_t(i)];
    ASSERT_EQ(o.rows, 1);
    EXPECT_TRUE(o.has_start);
    EXPECT_FALSE(o.has_end);
    // Episode 0 of env i: id = 0·K + i, seed = EpisodeSeed(kTraining, 5, i).
    EXPECT_EQ(o.header[0].episode_id(), uint64_t(i));
    EXPECT_EQ(o.start.seed(), EpisodeSeed(SeedStream::kTraining, 5, uint64_t(i)));
    EXPECT_EQ(o.header[0].step(), 0u);
    EXPECT_EQ(o.header[0].action_source(), msg::ACTION_NONE);
    const int dim = ref.obs_dim();
    ASSERT_EQ(int(o.obs[0].size()), dim);
    EXPECT_EQ(std::memcmp(o.obs[0].data(), ref.obs() + size_t(i) * dim, sizeof(float) * dim), 0);
    EXPECT_EQ(host_->phase(i), msg::PHASE_RUNNING);
  }
}

// Episodes of an evaluation stream are judged with the evaluation goal
// radius, as navsafe-bench-policy judges them; training-stream episodes use
// the training one unless a RESET asks for evaluation.
TEST_F(EnvHostTest, EvaluationStreamUsesTheEvaluationGoalRadius) {
  config::EnvConfig cfg;
  cfg.mutable_scenario()->set_goal_radius_m(0.5);
  cfg.set_eval_goal_radius_m(0.6);
  auto m = std::make_shared<Model>();
  ASSERT_TRUE(BuildModel(cfg, "test", m.get()).ok());
  for (const SeedStream stream : {SeedStream::kTraining, SeedStream::kEvaluation}) {
    HostOptions o = Options(1);
    o.stream = stream;
    MakeOwnedWithWorld(m, o);
    ASSERT_TRUE(host_->Reset(0, ResetRequest(), &out_[0]).ok());
    EXPECT_DOUBLE_EQ(out_[0].world[0].goal_radius_m(),
                     stream == SeedStream::kEvaluation ? 0.6 : 0.5);
    ResetRequest eval;
    eval.source = msg::RESET_SEED;
    eval.seed = 3;
    eval.evaluation = true;
    out_[0].Clear();
    ASSERT_TRUE(host_->Reset(0, eval, &out_[0]).ok());
    EXPECT_DOUBLE_EQ(out_[0].world[out_[0].rows - 1].goal_radius_m(), 0.6);
  }
}

// A RESET_BENCHMARK plays the host's set: with the crossing set
// (server config benchmark_crossing), the dense set or a crowd-suite family
// (benchmark_set) the people stand where GenerateBenchmarkScenario puts
// them for that set, not the paper set's.
TEST_F(EnvHostTest, BenchmarkResetPlaysTheHostsSet) {
  std::shared_ptr<const StaticWorld> world;
  const auto m = MakeModel();
  ASSERT_TRUE(BuildConfigWorld(*m, &world).ok());
  const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, 1, 3);
  int moved = 0;
  for (const BenchmarkSet& set :
       {PaperBenchmarkSet(), CrossingBenchmarkSet(), DenseBenchmarkSet(),
        SuiteBenchmarkSet(SetFamily::kCircle), SuiteBenchmarkSet(SetFamily::kCorridor)}) {
    HostOptions o = Options(1);
    o.benchmark_set = set;
    MakeOwnedWithWorld(m, o);
    ResetRequest r;
    r.source = msg::RESET_BENCHMARK;
    r.seed = seed;
    r.evaluation = true;
    ASSERT_TRUE(host_->Reset(0, r, &out_[0]).ok());
    Scenario want, paper;
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, set, seed, &want).ok());
    ASSERT_TRUE(GenerateBenchmarkScenario(*m, world, PaperBenchmarkSet(), seed, &paper).ok());
    const auto& humans = out_[0].world[0].humans();
    ASSERT_EQ(humans.size(), want.humans.size());
    for (size_t k = 0; k < humans.size(); ++k) {
      EXPECT_NEAR(humans[k].x_m(), want.humans[k].start.x, 1e-9);
      EXPECT_NEAR(humans[k].y_m(), want.humans[k].start.y, 1e-9);
      if (k >= paper.humans.size() ||
          std::abs(want.humans[k].start.x - paper.humans[k].start.x) > 1e-9) {
        ++moved;
      }
    }
  }
  EXPECT_GT(moved, 0);  // the crossing set moved somebody
}

TEST_F(EnvHostTest, ClassifiesActions) {
  ResetAll();
  const uint64_t ep = host_->episode_id(0);
  Action a{0.3, 0.1};
  EXPECT_EQ(host_->Offer(0, ep, 0, a, kBob), ActionVerdict::kForeign);          // not the owner
  EXPECT_EQ(host_->Offer(7, ep, 0, a, kAlice), ActionVerdict::kMalformed);      // no such env
  EXPECT_EQ(host_->Offer(0, ep, 5, a, kAlice), ActionVerdict::kMalformed);      // future step
  EXPECT_EQ(host_->Offer(0, ep + 9, 0, a, kAlice), ActionVerdict::kMalformed);  // future episode
  EXPECT_EQ(host_->Offer(0, ep, 0, a, kAlice), ActionVerdict::kAccepted);
  EXPECT_TRUE(host_->has_pending(0));
  EXPECT_EQ(host_->Offer(0, ep, 0, a, kAlice), ActionVerdict::kDuplicate);  // pending already
  out_[0].Clear();
  host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  EXPECT_EQ(host_->step(0), 1);
  EXPECT_EQ(host_->Offer(0, ep, 0, a, kAlice), ActionVerdict::kDuplicate);  // answered step
  EXPECT_EQ(host_->Offer(0, ep, 1, a, kAlice), ActionVerdict::kAccepted);
  out_[0].Clear();
  host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  EXPECT_EQ(host_->Offer(0, ep, 0, a, kAlice), ActionVerdict::kLate);  // two steps old
  const HostCounters& c = host_->counters();
  EXPECT_EQ(c.actions_received, 9u);
  EXPECT_EQ(c.actions_applied, 2u);
  EXPECT_EQ(c.actions_foreign, 1u);
  EXPECT_EQ(c.actions_malformed, 3u);
  EXPECT_EQ(c.actions_duplicate, 2u);
  EXPECT_EQ(c.actions_late, 1u);
}

TEST_F(EnvHostTest, IdleEnvTakesNoActions) {
  const PeerId nobody{};
  EXPECT_EQ(host_->Offer(1, 0, 0, Action(), nobody), ActionVerdict::kMalformed);
  EXPECT_EQ(host_->phase(1), msg::PHASE_IDLE);
}

TEST_F(EnvHostTest, StepEchoesTheAppliedCommandAndItsSource) {
  ResetAll();
  const uint64_t ep = host_->episode_id(0);
  // Out of the paper box (v ≤ 0.6): clamped by the core.
  ASSERT_EQ(host_->Offer(0, ep, 0, Action{5.0, 0.0}, kAlice), ActionVerdict::kAccepted);
  out_[0].Clear();
  host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  ASSERT_EQ(out_[0].rows, 1);
  const msg::StepHeader& h = out_[0].header[0];
  EXPECT_EQ(h.action_source(), msg::ACTION_CLIENT);
  EXPECT_EQ(h.action_step(), 0u);
  EXPECT_EQ(h.step(), 1u);
  EXPECT_DOUBLE_EQ(h.applied_v_mps(), 0.6);
  EXPECT_TRUE(h.action_clamped());
  // NaN: replaced by a stop.
  ASSERT_EQ(host_->Offer(0, ep, 1, Action{std::nan(""), 0.1}, kAlice), ActionVerdict::kAccepted);
  out_[0].Clear();
  host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  EXPECT_TRUE(out_[0].header[0].action_rejected());
  EXPECT_EQ(out_[0].header[0].applied_v_mps(), 0.0);
  // HOLD repeats the last applied command (the stop), STOP applies (0, 0).
  out_[0].Clear();
  host_->Step(0, msg::ACTION_HOLD, &out_[0]);
  EXPECT_EQ(out_[0].header[0].action_source(), msg::ACTION_HOLD);
  EXPECT_EQ(out_[0].header[0].applied_v_mps(), 0.0);
  EXPECT_EQ(host_->SumEnvCounters().actions_nonfinite, 1u);
  EXPECT_EQ(host_->SumEnvCounters().actions_clamped, 1u);
}

TEST_F(EnvHostTest, EpisodeEndEmitsFinalRowThenNextEpisode) {
  Make(MakeModel(/*max_steps=*/3), Options(1));
  ResetAll();
  const uint64_t ep0 = host_->episode_id(0);
  for (uint32_t s = 0; s < 3; ++s) {
    ASSERT_EQ(host_->Offer(0, ep0, s, Action{0.0, 0.0}, kAlice), ActionVerdict::kAccepted);
    out_[0].Clear();
    host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  }
  const EnvOutput& o = out_[0];
  ASSERT_EQ(o.rows, 2);
  EXPECT_TRUE(o.header[0].done());
  EXPECT_TRUE(o.header[0].truncated());
  EXPECT_EQ(o.header[0].outcome(), msg::OUTCOME_TIMEOUT);
  EXPECT_EQ(o.header[0].episode_id(), ep0);
  EXPECT_EQ(o.header[0].step(), 3u);
  ASSERT_TRUE(o.has_end);
  EXPECT_EQ(o.end.outcome(), msg::OUTCOME_TIMEOUT);
  EXPECT_EQ(o.end.steps(), 3u);
  ASSERT_TRUE(o.has_start);
  // Episode 1 of env 0 with K = 1: id 1, seed EpisodeSeed(·, 5, 1).
  EXPECT_EQ(o.header[1].episode_id(), 1u);
  EXPECT_EQ(o.start.seed(), EpisodeSeed(SeedStream::kTraining, 5, 1));
  EXPECT_FALSE(o.header[1].done());
  EXPECT_EQ(o.header[1].step(), 0u);
  EXPECT_EQ(host_->total_episodes(), 1u);
}

// A borrowing caller gets the same rows as a copying one, also when one call
// emits two (the final row, then the next episode's first, whose reset
// overwrites the env's observation) and when a reset aborts an episode.
TEST_F(EnvHostTest, BorrowedRowsEqualCopiedOnesAcrossEpisodeEnds) {
  auto model = MakeModel(/*max_steps=*/3);
  EnvHost copy(model, Options(1)), lend(model, Options(1));
  ASSERT_TRUE(copy.Init().ok());
  ASSERT_TRUE(lend.Init().ok());
  EnvOutput a, b;
  auto same = [&](const char* what) {
    ASSERT_EQ(a.rows, b.rows) << what;
    ASSERT_EQ(b.dim, a.dim) << what;
    for (int r = 0; r < a.rows; ++r) {
      EXPECT_EQ(a.header[r], b.header[r]) << what << " row " << r;
      ASSERT_EQ(int(a.obs[r].size()), b.dim) << what;
      EXPECT_EQ(std::memcmp(a.row(r), b.row(r), sizeof(float) * size_t(b.dim)), 0)
          << what << " row " << r;
    }
  };
  for (EnvHost* h : {&copy, &lend}) h->SetOwner(0, OwnerOf(kAlice));
  a.Clear();
  b.Clear();
  b.borrow = true;
  ASSERT_TRUE(copy.Reset(0, ResetRequest(), &a).ok());
  ASSERT_TRUE(lend.Reset(0, ResetRequest(), &b).ok());
  same("reset");
  bool two_rows = false;
  for (uint32_t s = 0; s < 7; ++s) {
    for (EnvHost* h : {&copy, &lend}) {
      ASSERT_EQ(h->Offer(0, h->episode_id(0), uint32_t(h->step(0)), Action{0.3, 0.1}, kAlice),
                ActionVerdict::kAccepted);
    }
    a.Clear();
    b.Clear();
    b.borrow = true;
    copy.Step(0, msg::ACTION_CLIENT, &a);
    lend.Step(0, msg::ACTION_CLIENT, &b);
    same("step");
    if (b.rows == 2) {
      two_rows = true;
      EXPECT_EQ(b.view[0], nullptr);  // copied before the reset
      EXPECT_NE(b.view[1], nullptr);  // the new episode's row points into the env
    }
  }
  EXPECT_TRUE(two_rows);
  ResetRequest r;
  r.source = msg::RESET_SEED;
  r.seed = 99;
  a.Clear();
  b.Clear();
  b.borrow = true;
  ASSERT_TRUE(copy.Reset(0, r, &a).ok());
  ASSERT_TRUE(lend.Reset(0, r, &b).ok());
  ASSERT_EQ(b.rows, 2);  // the aborted episode's row, then the new one
  same("aborting reset");
}

TEST_F(EnvHostTest, WithoutAutoResetAFinishedEnvWaits) {
  HostOptions ho = Options(1);
  ho.auto_reset = false;
  Make(MakeModel(/*max_steps=*/1), ho);
  ResetAll();
  const uint64_t ep = host_->episode_id(0);
  ASSERT_EQ(host_->Offer(0, ep, 0, Action(), kAlice), ActionVerdict::kAccepted);
  out_[0].Clear();
  host_->Step(0, msg::ACTION_CLIENT, &out_[0]);
  EXPECT_EQ(out_[0].rows, 1);
  EXPECT_TRUE(out_[0].header[0].done());
  EXPECT_FALSE(out_[0].has_start);
  EXPECT_EQ(host_->phase(0), msg::PHASE_FINISHED);
  // Answering the final observation is late: nothing runs.
  EXPECT_EQ(host_->Offer(0, ep, 1, Action(), kAlice), ActionVerdict::kLate);
}

TEST_F(EnvHostTest, ResetOfARunningEpisodeAbortsItFirst) {
  ResetAll();
  const uint64_t ep = host_->episode_id(1);
  ASSERT_EQ(host_->Offer(1, ep, 0, Action{0.2, 0.0}, kAlice), ActionVerdict::kAccepted);
  out_[1].Clear();
  host_->Step(1, msg::ACTION_CLIENT, &out_[1]);
  ResetRequest r;
  r.source = msg::RESET_SEED;
  r.seed = 1234;
  r.request_id = 77;
  out_[1].Clear();
  ASSERT_TRUE(host_->Reset(1, r, &out_[1]).ok());
  const EnvOutput& o = out_[1];
  ASSERT_EQ(o.rows, 2);
  EXPECT_TRUE(o.header[0].done());
  EXPECT_EQ(o.header[0].outcome(), msg::OUTCOME_ABORTED);
  EXPECT_EQ(o.header[0].episode_id(), ep);
  EXPECT_EQ(o.end.outcome(), msg::OUTCOME_ABORTED);
  EXPECT_EQ(o.start.seed(), 1234u);
  EXPECT_EQ(o.start.request_id(), 77u);
  EXPECT_GT(o.header[1].episode_id(), ep);  // ids only grow
  EXPECT_EQ(o.header[1].step(), 0u);
}

TEST_F(EnvHostTest, PauseDropsThePendingActionAndResumeReemitsTheObservation) {
  ResetAll();
  const uint64_t ep = host_->episode_id(0);
  ASSERT_EQ(host_->Offer(0, ep, 0, Action{0.2, 0.0}, kAlice), ActionVerdict::kAccepted);
  EXPECT_TRUE(host_->Pause(0));
  EXPECT_FALSE(host_->has_pending(0));
  EXPECT_EQ(host_->phase(0), msg::PHASE_PAUSED);
  // A paused env takes no actions.
  EXPECT_EQ(host_->Offer(0, ep, 0, Action(), kAlice), ActionVerdict::kLate);
  out_[0].Clear();
  ASSERT_TRUE(host_->Resume(0, &out_[0]));
  ASSERT_EQ(out_[0].rows, 1);
  EXPECT_EQ(out_[0].header[0].episode_id(), ep);
  EXPECT_EQ(out_[0].header[0].step(), 0u);
  EXPECT_FALSE(host_->Resume(0, &out_[0]));  // not paused any more
}

TEST_F(EnvHostTest, AbortEndsTheEpisodeAsTruncated) {
  ResetAll();
  out_[0].Clear();
  host_->Abort(0, &out_[0]);
  ASSERT_EQ(out_[0].rows, 1);
  EXPECT_TRUE(out_[0].header[0].done());
  EXPECT_TRUE(out_[0].header[0].truncated());
  EXPECT_EQ(out_[0].header[0].outcome(), msg::OUTCOME_ABORTED);
  EXPECT_EQ(host_->phase(0), msg::PHASE_IDLE);
  out_[0].Clear();
  host_->Abort(0, &out_[0]);  // nothing left to abort
  EXPECT_EQ(out_[0].rows, 0);
}

TEST_F(EnvHostTest, RealTimeKeepsTheLatestCommand) {
  HostOptions ho = Options(1);
  ho.realtime = true;
  Make(MakeModel(), ho);
  ResetAll();
  const uint64_t ep = host_->episode_id(0);
  for (int k = 0; k < 2; ++k) {
    out_[0].Clear();
    host_->Step(0, msg::ACTION_STOP, &out_[0]);
  }
  EXPECT_EQ(host_->Offer(0, ep, 2, Action{0.4, 0.0}, kAlice), ActionVerdict::kAccepted);
  EXPECT_EQ(host_->Offer(0, ep, 1, Action{0.1, 0.0}, kAlice), ActionVerdict::kLate);  // older
  EXPECT_EQ(host_->Offer(0, ep, 2, Action{0.5, 0.0}, kAlice), ActionVerdict::kAccepted);
  out_[0].Clear();
  host_->Step(0, msg::ACTION_LATEST, &out_[0]);
  EXPECT_DOUBLE_EQ(out_[0].header[0].applied_v_mps(), 0.5);
  EXPECT_EQ(out_[0].header[0].action_source(), msg::ACTION_LATEST);
}

TEST_F(EnvHostTest, PrepareResetChecksScenarioFilesAndSources) {
  ResetRequest r;
  r.source = msg::RESET_SCENARIO;
  r.scenario = "../profiles/paper.pbtxt";
  EXPECT_FALSE(host_->PrepareReset(&r).ok());
  r.scenario = "no_such_file.json";
  EXPECT_FALSE(host_->PrepareReset(&r).ok());
  r.scenario = "side_3.json";
  Status st = host_->PrepareReset(&r);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_TRUE(r.loaded);
  EXPECT_EQ(r.loaded->humans.size(), 3u);
  out_[0].Clear();
  ASSERT_TRUE(host_->Reset(0, r, &out_[0]).ok());
  EXPECT_EQ(host_->env(0).state().humans.size(), 3u);
  ResetRequest bad;
  bad.source = static_cast<msg::ResetSource>(42);
  EXPECT_FALSE(host_->PrepareReset(&bad).ok());
  ResetRequest many;
  many.source = msg::RESET_SEED;
  many.num_humans = 1000;
  EXPECT_FALSE(host_->PrepareReset(&many).ok());
}

TEST_F(EnvHostTest, CurriculumStageSetsHumansOfTheNextEpisodes) {
  const auto& stages = model_->cfg.curriculum().stage_humans();
  ASSERT_GT(stages.size(), 2);
  ASSERT_TRUE(host_->SetStage(2).ok());
  EXPECT_EQ(host_->num_humans(), stages.Get(2));
  EXPECT_FALSE(host_->SetStage(-1).ok());
  EXPECT_FALSE(host_->SetStage(stages.size()).ok());
  ResetAll();
  EXPECT_EQ(int(host_->env(0).state().humans.size()), stages.Get(2));
}

}  // namespace
}  // namespace server
}  // namespace navsafe
