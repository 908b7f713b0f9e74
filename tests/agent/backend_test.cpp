// InProcessBackend over the real VecEnv, and in-process evaluation: the two
// threads give the same results as one, timeouts are flagged truncated with
// a final observation, and the evaluation set does not depend on the batch.
#include "navsafe/agent/backend.h"

#include <gtest/gtest.h>

#include <cmath>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/evaluate.h"
#include "navsafe/agent/trainer.h"
#include "navsafe/common/model.h"

namespace navsafe {
namespace agent {
namespace {

std::shared_ptr<const Model> SmallModel(int max_steps) {
  config::EnvConfig cfg;
  cfg.mutable_world()->set_max_steps(max_steps);
  cfg.mutable_scenario()->set_num_humans(3);
  auto m = std::make_shared<Model>();
  const Status st = BuildModel(cfg, "backend_test", m.get());
  EXPECT_TRUE(st.ok()) << st.ToString();
  return m;
}

TEST(InProcessBackendTest, TwoThreadsMatchOne) {
  auto model = SmallModel(30);
  VecEnvOptions vo;
  vo.num_envs = 6;
  vo.base_seed = 7;
  Parallel2 one(false), two(true);
  InProcessBackend a(model, vo, &one), b(model, vo, &two);
  ASSERT_TRUE(a.Reset().ok());
  ASSERT_TRUE(b.Reset().ok());
  const ObsLayout& L = a.layout();
  std::vector<Action> act(6);
  for (int t = 0; t < 40; ++t) {
    for (int i = 0; i < 6; ++i) {
      act[i].v_mps = 0.1 * ((t + i) % 6);
      act[i].w_radps = 0.05 * ((t * i) % 5) - 0.1;
    }
    ASSERT_TRUE(a.Step(act.data()).ok());
    ASSERT_TRUE(b.Step(act.data()).ok());
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(a.result(i).done, b.result(i).done);
      EXPECT_EQ(a.result(i).reward.total, b.result(i).reward.total);
    }
    for (int j = 0; j < 6 * L.size; ++j) ASSERT_EQ(a.obs()[j], b.obs()[j]) << "step " << t;
  }
}

TEST(InProcessBackendTest, TimeoutIsTruncatedWithFinalObservation) {
  auto model = SmallModel(5);
  VecEnvOptions vo;
  vo.num_envs = 3;
  InProcessBackend be(model, vo, nullptr);
  ASSERT_TRUE(be.Reset().ok());
  std::vector<Action> stop(3);  // v = 0, w = 0: standing still
  std::vector<float> before(be.obs(), be.obs() + 3 * be.layout().size);
  for (int t = 0; t < 5; ++t) ASSERT_TRUE(be.Step(stop.data()).ok());
  for (int i = 0; i < 3; ++i) {
    const EnvStepResult& r = be.result(i);
    if (r.outcome == Outcome::kCollision) continue;  // a human walked into it
    EXPECT_TRUE(r.done);
    EXPECT_TRUE(r.truncated);
    EXPECT_EQ(r.outcome, Outcome::kTimeout);
    EXPECT_TRUE(r.valid);
    // The robot did not move: its final scan sees the walls as at the start
    // (humans move, so compare the robot block's goal distance only).
    const int ro = be.layout().robot_offset;
    EXPECT_NEAR(be.final_obs(i)[ro], before[size_t(i) * be.layout().size + ro], 1e-4);
  }
}

TEST(EvaluateTest, CountsEveryEpisodeOnceWhateverTheBatch) {
  auto model = SmallModel(25);
  pb::AgentConfig cfg = DefaultAgentConfig();
  cfg.set_variant(pb::VARIANT_DZ);
  Policy policy(cfg, MakeObsLayout(*model));
  policy.Init(1);
  EvalOptions eo;
  eo.episodes = 10;
  eo.num_envs = 4;
  EvalResult r4, r10;
  ASSERT_TRUE(Evaluate(&policy, model, eo, nullptr, &r4).ok());
  eo.num_envs = 10;
  ASSERT_TRUE(Evaluate(&policy, model, eo, nullptr, &r10).ok());
  EXPECT_EQ(r4.episodes, 10);
  EXPECT_EQ(r4.success + r4.collision + r4.timeout + r4.other, 10);
  EXPECT_EQ(r4.success, r10.success);
  EXPECT_EQ(r4.collision, r10.collision);
  EXPECT_EQ(r4.timeout, r10.timeout);
  EXPECT_NEAR(r4.mean_return, r10.mean_return, 1e-3);
}

TEST(EvaluateTest, RejectsPolicyOfAnotherLayout) {
  auto model = SmallModel(25);
  ObsLayout other = MakeObsLayout(*model);
  other.size += 1;
  Policy policy(DefaultAgentConfig(), other);
  EvalOptions eo;
  eo.episodes = 2;
  EvalResult r;
  EXPECT_EQ(Evaluate(&policy, model, eo, nullptr, &r).code(), Status::kInvalidArgument);
}

TEST(TrainerOnSimTest, OneUpdateRunsOnTheRealEnv) {
  auto model = SmallModel(20);
  pb::AgentConfig cfg = DefaultAgentConfig();
  config::EnvConfig env = model->cfg;
  ApplyVariant(pb::VARIANT_DZ, &cfg, &env);
  cfg.mutable_ppo()->set_num_envs(4);
  cfg.mutable_ppo()->set_rollout_steps(32);
  cfg.mutable_ppo()->set_minibatch_size(64);
  auto dz = std::make_shared<Model>();
  ASSERT_TRUE(BuildModel(env, "dz", dz.get()).ok());
  VecEnvOptions vo;
  vo.num_envs = 4;
  Parallel2 par(true);
  InProcessBackend be(dz, vo, &par);
  TrainerOptions to;
  to.agent = cfg;
  to.env = dz->cfg;
  to.progress = false;
  Trainer tr(to, &be, &par);
  ASSERT_TRUE(tr.Init().ok());
  UpdateLog log;
  const Status st = tr.RunUpdate(&log);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(log.env_steps, 128);
  EXPECT_GE(log.episodes, 4);  // 20-step episodes end within a 32-step rollout
  EXPECT_TRUE(std::isfinite(log.ppo.policy_loss));
  EXPECT_TRUE(std::isfinite(log.ppo.value_loss));
  EXPECT_GT(log.mean_speed_mps, 0.0);
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
