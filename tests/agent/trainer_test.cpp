// Trainer: checkpoint/resume of the whole learner state, mismatch errors,
// curriculum driven by the outcomes, JSON log lines, files in out_dir, the
// stop flag. Runs on the toy backend (no simulator needed).
#include "navsafe/agent/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "navsafe/agent/checkpoint.h"
#include "toy_backend.h"

namespace navsafe {
namespace agent {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("navsafe_trainer_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
}

TrainerOptions Options(int envs) {
  TrainerOptions to;
  to.agent = testing::ToyAgentConfig(envs);
  to.agent.mutable_ppo()->set_rollout_steps(16);
  to.progress = false;
  return to;
}

TEST(TrainerTest, ResumeRestoresLearnerState) {
  const std::string dir = TempDir("resume");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  to.out_dir = dir;
  Trainer a(to, &env, nullptr);
  ASSERT_TRUE(a.Init().ok());
  ASSERT_TRUE(a.Train(3 * 64).ok());
  EXPECT_EQ(a.updates(), 3);
  EXPECT_EQ(a.env_steps(), 3 * 64);
  ASSERT_TRUE(fs::exists(dir + "/latest.ckpt"));
  ASSERT_TRUE(fs::exists(dir + "/final.ckpt"));

  testing::ToyBackend env2(o);
  TrainerOptions to2 = Options(4);
  Trainer b(to2, &env2, nullptr);
  ASSERT_TRUE(b.Init().ok());
  EXPECT_NE(b.policy().net().params().values(), a.policy().net().params().values());
  ASSERT_TRUE(b.Resume(dir + "/final.ckpt").ok());
  EXPECT_EQ(b.policy().net().params().values(), a.policy().net().params().values());
  EXPECT_EQ(b.updater().adam().m(), a.updater().adam().m());
  EXPECT_EQ(b.updater().adam().v(), a.updater().adam().v());
  EXPECT_EQ(b.updater().adam().step(), a.updater().adam().step());
  EXPECT_EQ(b.env_steps(), a.env_steps());
  EXPECT_EQ(b.updates(), 3);
  EXPECT_EQ(b.episodes(), a.episodes());
  EXPECT_EQ(b.policy().normalizer().robot().mean, a.policy().normalizer().robot().mean);
  // Same checkpoint content either way (RNG state included).
  pb::Checkpoint ca, cb;
  a.ToCheckpoint(&ca);
  b.ToCheckpoint(&cb);
  EXPECT_EQ(ca.rng().DebugString(), cb.rng().DebugString());
  EXPECT_EQ(ca.SerializeAsString(), cb.SerializeAsString());
  // Training goes on from there.
  ASSERT_TRUE(b.Train(5 * 64).ok());
  EXPECT_EQ(b.updates(), 5);

  // Resumed into a new folder with nothing left to train: it still writes
  // the checkpoints there (the folder is made although no update ran).
  const std::string dir2 = TempDir("resume_done");
  testing::ToyBackend env3(o);
  TrainerOptions to3 = Options(4);
  to3.out_dir = dir2;
  Trainer c(to3, &env3, nullptr);
  ASSERT_TRUE(c.Init().ok());
  ASSERT_TRUE(c.Resume(dir + "/final.ckpt").ok());
  const Status st = c.Train(3 * 64);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(c.updates(), 3);
  EXPECT_TRUE(fs::exists(dir2 + "/final.ckpt"));
  fs::remove_all(dir);
  fs::remove_all(dir2);
}

TEST(TrainerTest, InitFromCopiesWeightsOfAnotherVariantAndStartsAFreshRun) {
  const std::string dir = TempDir("init_from");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  to.out_dir = dir;
  Trainer a(to, &env, nullptr);
  ASSERT_TRUE(a.Init().ok());
  ASSERT_TRUE(a.Train(3 * 64).ok());
  const std::string ck = dir + "/final.ckpt";

  // Another reward variant, the same network: Resume refuses, InitFrom
  // takes the weights and the normaliser but not the optimiser or counters.
  TrainerOptions t = Options(4);
  t.env.mutable_reward()->set_variant(config::REWARD_DYNAMIC);
  testing::ToyBackend env2(o);
  Trainer b(t, &env2, nullptr);
  ASSERT_TRUE(b.Init().ok());
  EXPECT_FALSE(b.Resume(ck).ok());
  const Status st = b.InitFrom(ck);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(b.policy().net().params().values(), a.policy().net().params().values());
  EXPECT_EQ(b.policy().normalizer().robot().mean, a.policy().normalizer().robot().mean);
  EXPECT_EQ(b.updater().adam().step(), 0);
  EXPECT_EQ(b.env_steps(), 0);
  EXPECT_EQ(b.updates(), 0);
  ASSERT_TRUE(b.Train(64).ok());
  EXPECT_EQ(b.updates(), 1);
  EXPECT_NE(b.policy().net().params().values(), a.policy().net().params().values());

  {  // Another network shape: refused, naming the file and the tensor.
    TrainerOptions t2 = Options(4);
    t2.agent.mutable_network()->set_shared_sizes(0, 33);
    Trainer c(t2, &env2, nullptr);
    ASSERT_TRUE(c.Init().ok());
    const Status bad = c.InitFrom(ck);
    EXPECT_EQ(bad.code(), Status::kInvalidArgument);
    EXPECT_NE(bad.message().find(ck), std::string::npos) << bad.message();
    EXPECT_NE(bad.message().find("shared0"), std::string::npos) << bad.message();
  }
  {  // A missing file.
    Trainer c(Options(4), &env2, nullptr);
    ASSERT_TRUE(c.Init().ok());
    EXPECT_FALSE(c.InitFrom(dir + "/absent.ckpt").ok());
  }
  fs::remove_all(dir);
}

TEST(TrainerTest, ResumeRejectsMismatchedCheckpoints) {
  const std::string dir = TempDir("mismatch");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  to.out_dir = dir;
  Trainer a(to, &env, nullptr);
  ASSERT_TRUE(a.Init().ok());
  ASSERT_TRUE(a.Train(64).ok());
  const std::string ck = dir + "/final.ckpt";

  {  // Another variant.
    TrainerOptions t = Options(4);
    t.agent.set_variant(pb::VARIANT_SZ);
    t.agent.mutable_network()->set_encoder(pb::ENCODER_MLP);
    Trainer b(t, &env, nullptr);
    ASSERT_TRUE(b.Init().ok());
    const Status st = b.Resume(ck);
    EXPECT_EQ(st.code(), Status::kInvalidArgument);
    EXPECT_NE(st.message().find("variant raw"), std::string::npos) << st.message();
  }
  {  // Another network shape.
    TrainerOptions t = Options(4);
    t.agent.mutable_network()->set_shared_sizes(0, 33);
    Trainer b(t, &env, nullptr);
    ASSERT_TRUE(b.Init().ok());
    const Status st = b.Resume(ck);
    EXPECT_EQ(st.code(), Status::kInvalidArgument);
    EXPECT_NE(st.message().find("shared0"), std::string::npos) << st.message();
  }
  {  // Another reward variant in the env config.
    TrainerOptions t = Options(4);
    t.env.mutable_reward()->set_variant(config::REWARD_DYNAMIC);
    Trainer b(t, &env, nullptr);
    ASSERT_TRUE(b.Init().ok());
    const Status st = b.Resume(ck);
    EXPECT_EQ(st.code(), Status::kInvalidArgument);
    EXPECT_NE(st.message().find("reward.variant"), std::string::npos) << st.message();
  }
  {  // A truncated file.
    std::ifstream in(ck, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string cut = dir + "/cut.ckpt";
    std::ofstream(cut, std::ios::binary) << ss.str().substr(0, ss.str().size() / 3);
    Trainer b(Options(4), &env, nullptr);
    ASSERT_TRUE(b.Init().ok());
    EXPECT_EQ(b.Resume(cut).code(), Status::kCorrupt);
  }
  fs::remove_all(dir);
}

TEST(TrainerTest, CurriculumPromotesOnSuccess) {
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  o.always_succeed = true;
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  auto* c = to.env.mutable_curriculum();
  c->set_enabled(true);
  for (int n : {7, 10, 11}) c->add_stage_humans(n);
  c->set_window_episodes(20);
  Trainer tr(to, &env, nullptr);
  ASSERT_TRUE(tr.Init().ok());
  UpdateLog log;
  ASSERT_TRUE(tr.RunUpdate(&log).ok());  // 64 successful episodes
  EXPECT_EQ(log.success_rate, 1.0);
  EXPECT_EQ(tr.curriculum().stage(), 2);
  EXPECT_EQ(env.num_humans(), 11);
  // Stage 0's count was set at the start, then each promotion.
  EXPECT_EQ(env.humans_history(), (std::vector<int>{7, 10, 11}));
  EXPECT_EQ(log.stage, 2);
  EXPECT_EQ(log.num_humans, 11);
}

TEST(TrainerTest, CurriculumDemotesOnFailure) {
  const std::string dir = TempDir("demote");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  o.max_steps = 1;  // every episode times out at once
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  auto* c = to.env.mutable_curriculum();
  c->set_enabled(true);
  for (int n : {7, 10, 11}) c->add_stage_humans(n);
  c->set_window_episodes(10);
  // Start from stage 2 through a checkpoint.
  Trainer a(to, &env, nullptr);
  ASSERT_TRUE(a.Init().ok());
  pb::Checkpoint ck;
  a.ToCheckpoint(&ck);
  ck.set_curriculum_stage(2);
  fs::create_directories(dir);
  ASSERT_TRUE(WriteCheckpointFile(dir + "/s2.ckpt", ck).ok());
  Trainer b(to, &env, nullptr);
  ASSERT_TRUE(b.Init().ok());
  ASSERT_TRUE(b.Resume(dir + "/s2.ckpt").ok());
  EXPECT_EQ(b.curriculum().stage(), 2);
  UpdateLog log;
  ASSERT_TRUE(b.RunUpdate(&log).ok());
  EXPECT_EQ(log.timeout_rate, 1.0);
  EXPECT_EQ(b.curriculum().stage(), 0);
  EXPECT_EQ(env.num_humans(), 7);
  fs::remove_all(dir);
}

TEST(TrainerTest, WritesJsonLogWithEveryTerm) {
  const std::string dir = TempDir("log");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  testing::ToyBackend env(o);
  TrainerOptions to = Options(4);
  to.out_dir = dir;
  Trainer tr(to, &env, nullptr);
  ASSERT_TRUE(tr.Init().ok());
  ASSERT_TRUE(tr.Train(2 * 64).ok());
  std::ifstream in(dir + "/train_log.jsonl");
  std::string line;
  int lines = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++lines;
    last = line;
  }
  EXPECT_EQ(lines, 2);
  for (const char* key :
       {"\"update\":2",      "\"env_steps\":128",  "\"success_rate\"", "\"collision_rate\"",
        "\"timeout_rate\"",  "\"mean_speed_mps\"", "\"arrival\"",      "\"collision\"",
        "\"progress\"",      "\"static_zone\"",    "\"dynamic_zone\"", "\"near_obstacle\"",
        "\"policy_loss\"",   "\"value_loss\"",     "\"approx_kl\"",    "\"entropy\"",
        "\"clip_fraction\"", "\"steps_per_s\"",    "\"stage\"",        "\"eta_s\""}) {
    EXPECT_NE(last.find(key), std::string::npos) << key << " in " << last;
  }
  EXPECT_EQ(last.front(), '{');
  EXPECT_EQ(last.back(), '}');
  EXPECT_TRUE(fs::exists(dir + "/agent_config.pbtxt"));
  EXPECT_TRUE(fs::exists(dir + "/env_config.pbtxt"));
  EXPECT_FALSE(fs::exists(dir + "/latest.ckpt.tmp"));
  fs::remove_all(dir);
}

TEST(TrainerTest, StopFlagEndsTrainingWithACheckpoint) {
  const std::string dir = TempDir("stop");
  testing::ToyBackend::Options o;
  o.num_envs = 4;
  testing::ToyBackend env(o);
  std::atomic<bool> stop{false};
  TrainerOptions to = Options(4);
  to.out_dir = dir;
  to.stop = &stop;
  Trainer tr(to, &env, nullptr);
  ASSERT_TRUE(tr.Init().ok());
  tr.SetUpdateCallback([&](const UpdateLog& l) {
    if (l.update == 2) stop = true;
  });
  ASSERT_TRUE(tr.Train(100 * 64).ok());
  EXPECT_EQ(tr.updates(), 2);
  EXPECT_TRUE(fs::exists(dir + "/latest.ckpt"));
  EXPECT_FALSE(fs::exists(dir + "/final.ckpt"));
  fs::remove_all(dir);
}

// ppo.timeout_terminates reaches the value targets through the trainer: a
// critic trained with a timeout penalty expects it one step before the time
// limit; the default (bootstrap) one does not.
TEST(TrainerTest, TimeoutTerminationTeachesTheCriticTheTimeLimit) {
  auto value_before_timeout = [](bool terminate) {
    testing::ToyBackend::Options o;
    o.num_envs = 8;
    o.max_steps = 8;
    testing::ToyBackend env(o);
    TrainerOptions to = Options(8);
    to.agent.mutable_ppo()->set_timeout_terminates(terminate);
    if (terminate) to.agent.mutable_ppo()->set_timeout_reward(-5.0);
    Trainer tr(to, &env, nullptr);
    EXPECT_TRUE(tr.Init().ok());
    UpdateLog log;
    for (int u = 0; u < 60; ++u) EXPECT_TRUE(tr.RunUpdate(&log).ok());
    // Stand still for 7 of the 8 steps: the last observation before the
    // time limit, far from every goal (≥ 0.5 away).
    testing::ToyBackend probe(o);
    EXPECT_TRUE(probe.Reset().ok());
    std::vector<Action> zero(o.num_envs);
    for (int t = 0; t < 7; ++t) EXPECT_TRUE(probe.Step(zero.data()).ok());
    const int D = probe.layout().size;
    std::vector<float> x(size_t(o.num_envs) * D);
    tr.policy().normalizer().Normalize(probe.obs(), o.num_envs, x.data());
    std::vector<float> v(o.num_envs);
    tr.policy().Values(x.data(), o.num_envs, v.data());
    double mean = 0;
    for (float e : v) mean += e / o.num_envs;
    return mean;
  };
  const double bootstrap = value_before_timeout(false);
  const double terminal = value_before_timeout(true);
  EXPECT_LT(terminal, bootstrap - 2.0) << "bootstrap " << bootstrap << ", terminal " << terminal;
  EXPECT_LT(terminal, -2.0);
}

TEST(TrainerTest, RejectsBackendOfAnotherSize) {
  testing::ToyBackend::Options o;
  o.num_envs = 3;
  testing::ToyBackend env(o);
  Trainer tr(Options(4), &env, nullptr);
  const Status st = tr.Init();
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("num_envs"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
