#include "navsafe/common/vec_env.h"

#include <gtest/gtest.h>

#include <cstring>

#include "navsafe/common/curriculum.h"
#include "navsafe/common/record.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;

TEST(VecEnvTest, AutoResetKeepsFinalObservationAndUsesNextSeed) {
  auto m = LoadProfile("paper");
  m->cfg.mutable_world()->set_max_steps(5);
  VecEnvOptions opt;
  opt.num_envs = 2;
  opt.base_seed = 9;
  VecEnv venv(m, opt);
  ASSERT_TRUE(venv.ResetAll().ok());
  const uint64_t first_seed = venv.env(1).state().seed;
  EXPECT_EQ(first_seed, EpisodeSeed(SeedStream::kTraining, 9, 1));
  std::vector<Action> acts(2, Action{0.0, 0.0});
  int episodes = 0;
  venv.SetEpisodeCallback([&](int, Outcome o, double, int steps) {
    EXPECT_EQ(o, Outcome::kTimeout);
    EXPECT_EQ(steps, 5);
    ++episodes;
  });
  for (int t = 0; t < 4; ++t) {
    venv.Step(acts.data());
    ASSERT_FALSE(venv.info(0).done);
  }
  std::vector<float> before(venv.obs() + venv.obs_dim(), venv.obs() + 2 * venv.obs_dim());
  venv.Step(acts.data());
  ASSERT_TRUE(venv.info(1).done);
  EXPECT_TRUE(venv.info(1).truncated);
  EXPECT_EQ(episodes, 2);
  // Final observation: time index 5/5, the new episode's: 0.
  const int t_idx = venv.layout().robot_offset + 9;
  EXPECT_FLOAT_EQ(venv.final_obs(1)[t_idx], 1.0f);
  EXPECT_FLOAT_EQ(venv.obs()[venv.obs_dim() + t_idx], 0.0f);
  EXPECT_EQ(venv.final_state(1).step, 5);
  // Episode 1 of env 1 has index 1·num_envs + 1.
  EXPECT_EQ(venv.env(1).state().seed, EpisodeSeed(SeedStream::kTraining, 9, 3));
  EXPECT_EQ(venv.env(1).state().step, 0);
}

TEST(VecEnvTest, StepRangeEqualsStep) {
  auto m = LoadProfile("table1");
  VecEnvOptions opt;
  opt.num_envs = 4;
  VecEnv a(m, opt), b(m, opt);
  ASSERT_TRUE(a.ResetAll().ok());
  ASSERT_TRUE(b.ResetAll().ok());
  std::vector<Action> acts(4, Action{0.8, 0.1});
  for (int t = 0; t < 50; ++t) {
    a.Step(acts.data());
    b.StepRange(2, 4, acts.data());
    b.StepRange(0, 2, acts.data());
  }
  EXPECT_EQ(0, std::memcmp(a.obs(), b.obs(), sizeof(float) * 4 * a.obs_dim()));
}

TEST(CurriculumTest, PromotesAndDemotes) {
  config::CurriculumConfig c;
  c.set_enabled(true);
  for (int n : {7, 10, 11}) c.add_stage_humans(n);
  c.set_window_episodes(10);
  c.set_promote_threshold(0.85);
  c.set_demote_threshold(0.6);
  Curriculum cur(c, 7);
  EXPECT_EQ(cur.num_humans(), 7);
  for (int i = 0; i < 9; ++i) EXPECT_FALSE(cur.Record(Outcome::kSuccess, 1.0));
  EXPECT_TRUE(cur.Record(Outcome::kSuccess, 1.0));
  EXPECT_EQ(cur.stage(), 1);
  EXPECT_EQ(cur.num_humans(), 10);
  // 5 of 10 successes < 0.6: back to stage 0.
  bool changed = false;
  for (int i = 0; i < 10; ++i)
    changed = cur.Record(i % 2 ? Outcome::kSuccess : Outcome::kCollision, 0);
  EXPECT_TRUE(changed);
  EXPECT_EQ(cur.stage(), 0);
  // Mean-reward metric.
  c.set_metric(config::CURRICULUM_MEAN_REWARD);
  c.set_promote_threshold(1.5);
  c.set_demote_threshold(-10);
  Curriculum cr(c, 7);
  for (int i = 0; i < 10; ++i) cr.Record(Outcome::kTimeout, 2.0);
  EXPECT_EQ(cr.stage(), 1);
  // Disabled: never moves.
  c.set_enabled(false);
  Curriculum off(c, 9);
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(off.Record(Outcome::kSuccess, 2.0));
  EXPECT_EQ(off.num_humans(), 9);
}

TEST(RecordTest, RoundTripAndTruncatedTail) {
  auto m = LoadProfile("paper");
  VecEnvOptions opt;
  opt.num_envs = 1;
  VecEnv venv(m, opt);
  ASSERT_TRUE(venv.ResetAll().ok());
  const std::string path =
      std::string(::testing::TempDir()) + "navsafe_" + std::to_string(::getpid()) + "_ep.navrec";
  RecordWriter w;
  ASSERT_TRUE(w.Open(path).ok());
  Env& env = venv.env(0);
  ASSERT_TRUE(w.BeginEpisode(env).ok());
  for (int t = 0; t < 20; ++t) {
    StepInfo info = env.Step(Action{0.5, 0.1});
    ASSERT_TRUE(w.AddStep(env, info).ok());
  }
  ASSERT_TRUE(w.EndEpisode(Outcome::kTimeout, 20, env.state().path_length_m).ok());
  ASSERT_TRUE(w.BeginEpisode(env).ok());
  ASSERT_TRUE(w.Close().ok());
  std::vector<EpisodeRecord> eps;
  bool truncated = true;
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_FALSE(truncated);
  ASSERT_EQ(eps.size(), 2u);
  EXPECT_TRUE(eps[0].complete);
  EXPECT_FALSE(eps[1].complete);
  ASSERT_EQ(eps[0].steps.size(), 21u);
  EXPECT_EQ(eps[0].steps.back().step(), 20);
  EXPECT_FLOAT_EQ(eps[0].steps.back().robot_x(), static_cast<float>(env.state().robot.pos.x));
  EXPECT_EQ(eps[0].steps[0].humans_size(), 7);
  EXPECT_EQ(eps[0].footer.outcome(), static_cast<int>(Outcome::kTimeout));
  // Cut the file mid-entry: everything before the cut is kept.
  {
    std::ifstream in(path, std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(path, std::ios::binary | std::ios::trunc) << all.substr(0, all.size() - 7);
  }
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_TRUE(truncated);
  ASSERT_GE(eps.size(), 1u);
  EXPECT_TRUE(eps[0].complete);
  EXPECT_EQ(ReadRecords("/nonexistent.navrec", &eps).code(), Status::kNotFound);
}

}  // namespace
}  // namespace navsafe
