// PPO: GAE against hand-computed values (termination vs truncation
// bootstrap), Gaussian log-prob/entropy, action mapping, invalid
// transitions left out of the loss, and a learning test on a toy 2-D
// point-reaching task that PPO must solve.
#include "navsafe/agent/ppo.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "navsafe/agent/policy.h"
#include "navsafe/agent/trainer.h"
#include "test_util.h"
#include "toy_backend.h"

namespace navsafe {
namespace agent {
namespace {

TEST(GaeTest, MatchesHandComputedWithTerminationAndTruncation) {
  // One env, 4 steps: step 1 terminates, step 2 is a timeout (truncated,
  // bootstrap 5), step 3 runs on (last value 10).
  RolloutBuffer b;
  b.Resize(4, 1, 1);
  const float r[4] = {1, 2, 3, 4}, v[4] = {0.5f, 1.0f, 1.5f, 2.0f};
  for (int t = 0; t < 4; ++t) {
    b.rewards[t] = r[t];
    b.values[t] = v[t];
  }
  b.terminated[1] = 1;
  b.truncated[2] = 1;
  b.bootstrap[2] = 5.0f;
  b.last_values[0] = 10.0f;
  const double g = 0.9, l = 0.8;
  ComputeGae(g, l, &b);
  const double d3 = 4 + g * 10 - 2.0;   // runs on into last_values
  const double d2 = 3 + g * 5 - 1.5;    // truncated: bootstrap, chain cut
  const double d1 = 2 + 0 - 1.0;        // terminated: no bootstrap
  const double d0 = 1 + g * 1.0 - 0.5;  // next value V(1)
  const double a3 = d3, a2 = d2, a1 = d1, a0 = d0 + g * l * a1;
  EXPECT_NEAR(b.advantages[3], a3, 1e-5);
  EXPECT_NEAR(b.advantages[2], a2, 1e-5);
  EXPECT_NEAR(b.advantages[1], a1, 1e-5);
  EXPECT_NEAR(b.advantages[0], a0, 1e-5);
  for (int t = 0; t < 4; ++t) EXPECT_NEAR(b.returns[t], b.advantages[t] + v[t], 1e-5);
}

TEST(ReadStepTest, TimeoutsBootstrapUnlessTheTimeLimitIsPartOfTheTask) {
  pb::PpoConfig spec;  // the default: SPEC §7
  LearnerStep s = ReadStep(spec, 0.5, true, true, Outcome::kTimeout);
  EXPECT_TRUE(s.truncated);
  EXPECT_FALSE(s.terminated);
  EXPECT_FLOAT_EQ(s.reward, 0.5f);
  s = ReadStep(spec, -4.0, true, false, Outcome::kCollision);
  EXPECT_TRUE(s.terminated);
  EXPECT_FALSE(s.truncated);
  s = ReadStep(spec, 0.1, false, false, Outcome::kRunning);
  EXPECT_FALSE(s.terminated || s.truncated);

  pb::PpoConfig timed;
  timed.set_timeout_terminates(true);
  timed.set_timeout_reward(-2.0);
  s = ReadStep(timed, 0.5, true, true, Outcome::kTimeout);
  EXPECT_TRUE(s.terminated);
  EXPECT_FALSE(s.truncated);
  EXPECT_FLOAT_EQ(s.reward, -1.5f);
  // A slot aborted from outside (its server went away) is not the task's
  // time limit: it still bootstraps, unpaid.
  s = ReadStep(timed, 0.0, true, true, Outcome::kAborted);
  EXPECT_TRUE(s.truncated);
  EXPECT_FALSE(s.terminated);
  EXPECT_FLOAT_EQ(s.reward, 0.0f);
  s = ReadStep(timed, 2.0, true, false, Outcome::kSuccess);
  EXPECT_TRUE(s.terminated);
  EXPECT_FLOAT_EQ(s.reward, 2.0f);
  s = ReadStep(timed, 0.1, false, false, Outcome::kRunning);
  EXPECT_FALSE(s.terminated || s.truncated);
  EXPECT_FLOAT_EQ(s.reward, 0.1f);
}

TEST(GaeTest, EnvsAreIndependent) {
  RolloutBuffer b;
  b.Resize(2, 2, 1);
  // Env 0: rewards 1, 1; env 1: rewards 0, 0; all values 0, last values 0.
  b.rewards[b.index(0, 0)] = 1;
  b.rewards[b.index(1, 0)] = 1;
  ComputeGae(0.5, 1.0, &b);
  EXPECT_NEAR(b.advantages[b.index(1, 0)], 1.0, 1e-6);
  EXPECT_NEAR(b.advantages[b.index(0, 0)], 1.5, 1e-6);
  EXPECT_EQ(b.advantages[b.index(0, 1)], 0.0f);
  EXPECT_EQ(b.advantages[b.index(1, 1)], 0.0f);
}

TEST(GaussianTest, LogProbAndEntropyMatchClosedForm) {
  const double u[2] = {0.3, -1.0}, mean[2] = {0.1, 0.5}, ls[2] = {-0.5, 0.2};
  double expect = 0;
  for (int j = 0; j < 2; ++j) {
    const double s = std::exp(ls[j]);
    expect += -0.5 * std::pow((u[j] - mean[j]) / s, 2) - std::log(s) - 0.5 * std::log(2 * M_PI);
  }
  EXPECT_NEAR(GaussianLogProb(u, mean, ls, 2), expect, 1e-12);
  EXPECT_NEAR(GaussianEntropy(ls, 2), 2 * (0.5 + 0.5 * std::log(2 * M_PI)) - 0.3, 1e-12);
}

TEST(ActionMapTest, ClipsAndMapsAffinely) {
  ActionBox box;
  box.v_min_mps = 0.0;
  box.v_max_mps = 1.2;
  box.w_min_radps = -0.5;
  box.w_max_radps = 0.5;
  Action a = MapAction(box, 0.0f, 0.0f);
  EXPECT_DOUBLE_EQ(a.v_mps, 0.6);
  EXPECT_DOUBLE_EQ(a.w_radps, 0.0);
  a = MapAction(box, -3.0f, 7.0f);  // clipped to −1, +1
  EXPECT_DOUBLE_EQ(a.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(a.w_radps, 0.5);
  a = MapAction(box, 0.5f, -0.5f);
  EXPECT_DOUBLE_EQ(a.v_mps, 0.9);
  EXPECT_DOUBLE_EQ(a.w_radps, -0.25);
}

// The expected executed action E[clip(u, −1, 1)], u ~ N(mu, sigma²),
// against a Monte Carlo estimate; a mean past the bound still moves when
// the spread reaches inside; no spread gives the clipped mean.
TEST(ActionMapTest, ExpectedClippedActionMatchesMonteCarlo) {
  Rng rng(5);
  for (const double mu : {-2.0, -1.3, -0.4, 0.0, 0.7, 1.5}) {
    for (const double sigma : {0.1, 0.65, 2.0}) {
      const int n = 200000;
      double sum = 0.0;
      for (int i = 0; i < n; ++i) sum += std::clamp(mu + sigma * rng.Normal(), -1.0, 1.0);
      EXPECT_NEAR(ExpectedClipped(mu, sigma), sum / n, 0.01) << mu << " " << sigma;
    }
  }
  EXPECT_GT(ExpectedClipped(-1.3, 0.65), -0.95);  // v > 0: a creep, not a standstill
  EXPECT_NEAR(ExpectedClipped(0.3, 0.65), -ExpectedClipped(-0.3, 0.65), 1e-12);
  EXPECT_DOUBLE_EQ(ExpectedClipped(-1.3, 0.0), -1.0);
  EXPECT_DOUBLE_EQ(ExpectedClipped(0.4, 0.0), 0.4);
}

// The policy's "expected" deterministic action is E[clip(u)] of each
// sample's Gaussian, mapped onto the box; "mean" is the clipped mean.
TEST(ActionMapTest, PolicyExpectedActionIsTheExpectedClippedMean) {
  pb::AgentConfig cfg;
  cfg.set_variant(pb::VARIANT_DZ);
  cfg.mutable_network()->set_lstm_hidden(6);
  cfg.mutable_network()->add_lidar_sizes(8);
  cfg.mutable_network()->add_shared_sizes(8);
  const ObsLayout layout = testing::MakeLayout(12, 4, 3);
  Policy p(cfg, layout);
  p.Init(5);
  Rng rng(2);
  const int n = 16;
  std::vector<float> obs(size_t(n) * layout.size);
  for (int r = 0; r < n; ++r) testing::RandomObs(layout, r % 4, &rng, obs.data() + r * layout.size);
  ActionBox box;
  box.v_min_mps = 0.0;
  box.v_max_mps = 1.2;
  box.w_min_radps = -0.5;
  box.w_max_radps = 0.5;
  std::vector<Action> mean_act(n), exp_act(n);
  PolicyOutput out;
  p.Act(obs.data(), n, true, nullptr, box, mean_act.data(), &out);  // out.u = the means
  p.set_deterministic_action(Policy::DeterministicAction::kExpected);
  p.Act(obs.data(), n, true, nullptr, box, exp_act.data(), nullptr);
  const auto log_std = p.net().log_std();
  int differ = 0;
  for (int b = 0; b < n; ++b) {
    const double u0 = ExpectedClipped(out.u[size_t(b) * 2], std::exp(log_std[0]));
    const double u1 = ExpectedClipped(out.u[size_t(b) * 2 + 1], std::exp(log_std[1]));
    const Action want = MapAction(box, float(u0), float(u1));
    EXPECT_NEAR(exp_act[b].v_mps, want.v_mps, 1e-5);
    EXPECT_NEAR(exp_act[b].w_radps, want.w_radps, 1e-5);
    differ += std::abs(exp_act[b].v_mps - mean_act[b].v_mps) > 1e-4;
  }
  EXPECT_GT(differ, 0);  // the two modes are not the same action
  Policy::DeterministicAction a;
  EXPECT_TRUE(ParseDeterministicAction("expected", &a).ok());
  EXPECT_EQ(a, Policy::DeterministicAction::kExpected);
  EXPECT_FALSE(ParseDeterministicAction("median", &a).ok());
}

TEST(PpoUpdaterTest, InvalidTransitionsAreLeftOut) {
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  o.invalid_every = 3;
  testing::ToyBackend env(o);
  pb::AgentConfig cfg = testing::ToyAgentConfig(4);
  cfg.mutable_ppo()->set_rollout_steps(30);
  TrainerOptions to;
  to.agent = cfg;
  to.progress = false;
  Trainer tr(to, &env, nullptr);
  ASSERT_TRUE(tr.Init().ok());
  UpdateLog log;
  ASSERT_TRUE(tr.RunUpdate(&log).ok());
  // Steps 3, 6, …, 30 of each env are invalid: 10 of 30.
  EXPECT_EQ(log.invalid_transitions, 4 * 10);
  EXPECT_EQ(log.ppo.samples, 4 * 20);
}

TEST(PpoUpdaterTest, OneThreadAndTwoThreadsAgree) {
  // The same update computed with the minibatch on one or two threads.
  auto run = [](bool two) {
    testing::ToyBackend::Options o;
    o.num_envs = 8;
    testing::ToyBackend env(o);
    pb::AgentConfig cfg = testing::ToyAgentConfig(8);
    cfg.mutable_ppo()->set_minibatch_size(512);  // 2 micro-batches
    Parallel2 par(two);
    TrainerOptions to;
    to.agent = cfg;
    to.progress = false;
    Trainer tr(to, &env, &par);
    EXPECT_TRUE(tr.Init().ok());
    UpdateLog log;
    EXPECT_TRUE(tr.RunUpdate(&log).ok());
    return tr.policy().net().params().values();
  };
  const std::vector<float> a = run(false), b = run(true);
  ASSERT_EQ(a.size(), b.size());
  double max_diff = 0;
  for (size_t j = 0; j < a.size(); ++j)
    max_diff = std::max(max_diff, double(std::abs(a[j] - b[j])));
  EXPECT_LT(max_diff, 1e-4);
}

TEST(PpoScheduleTest, LearningRateAndLogStdCapFollowTheRunsProgress) {
  pb::PpoConfig p;
  p.set_learning_rate(1e-3);
  PpoSchedule s = ScheduleAt(p, 0.25);
  EXPECT_DOUBLE_EQ(s.learning_rate, 0.75e-3);
  EXPECT_TRUE(std::isinf(s.log_std_cap));  // no cap unless configured
  p.set_anneal_lr(false);
  p.set_log_std_cap(-1.0);
  s = ScheduleAt(p, 0.25);
  EXPECT_DOUBLE_EQ(s.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(s.log_std_cap, -1.0);  // constant without a final value
  p.set_log_std_cap_final(-2.0);
  EXPECT_DOUBLE_EQ(ScheduleAt(p, 0.25).log_std_cap, -1.25);
  EXPECT_DOUBLE_EQ(ScheduleAt(p, 1.5).log_std_cap, -2.0);  // progress clamped to [0, 1]
  EXPECT_DOUBLE_EQ(ScheduleAt(p, -1.0).log_std_cap, -1.0);
}

TEST(PpoUpdaterTest, LogStdCapHoldsTheLogStdDownAlongTheRun) {
  // Two updates of a run: the first at progress 0 (cap -1), the second at
  // progress 0.5 (cap -1.5). The net starts at log-std 0, above both.
  auto run = [](bool capped) {
    testing::ToyBackend::Options o;
    o.num_envs = 4;
    testing::ToyBackend env(o);
    pb::AgentConfig cfg = testing::ToyAgentConfig(4);
    cfg.mutable_ppo()->set_rollout_steps(16);
    cfg.mutable_network()->set_init_log_std(0.0);
    cfg.mutable_trainer()->set_total_steps(128);
    if (capped) {
      cfg.mutable_ppo()->set_log_std_cap(-1.0);
      cfg.mutable_ppo()->set_log_std_cap_final(-2.0);
    }
    TrainerOptions to;
    to.agent = cfg;
    to.progress = false;
    Trainer tr(to, &env, nullptr);
    EXPECT_TRUE(tr.Init().ok());
    std::vector<std::array<float, 2>> ls;
    for (int u = 0; u < 2; ++u) {
      UpdateLog log;
      EXPECT_TRUE(tr.RunUpdate(&log).ok());
      const auto v = tr.policy().net().log_std();
      ls.push_back({v[0], v[1]});
    }
    return ls;
  };
  const auto capped = run(true), free = run(false);
  for (int j = 0; j < 2; ++j) {
    EXPECT_FLOAT_EQ(capped[0][j], -1.0f);
    EXPECT_FLOAT_EQ(capped[1][j], -1.5f);
    EXPECT_GT(free[1][j], -0.5f);  // uncapped it stays near its start
  }
}

TEST(PpoLearningTest, SolvesPointReaching) {
  testing::ToyBackend::Options o;
  o.num_envs = 16;
  o.seed = 5;
  testing::ToyBackend env(o);
  TrainerOptions to;
  to.agent = testing::ToyAgentConfig(16);
  to.progress = false;
  Trainer tr(to, &env, nullptr);
  ASSERT_TRUE(tr.Init().ok());
  const double before = testing::ToySuccessRate(&tr.policy(), 200, 99);
  double last_train_success = 0;
  tr.SetUpdateCallback([&](const UpdateLog& l) { last_train_success = l.success_rate; });
  ASSERT_TRUE(tr.Train(60 * 1024).ok());
  // Evaluation episodes use seeds the training never saw.
  const double after = testing::ToySuccessRate(&tr.policy(), 200, 99);
  std::printf("toy success before %.3f after %.3f\n", before, after);
  EXPECT_LT(before, 0.5);
  EXPECT_GT(after, 0.9) << "before " << before << ", last training success " << last_train_success;
  EXPECT_GT(after, before + 0.3);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
