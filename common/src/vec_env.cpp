#include "navsafe/common/vec_env.h"

#include <cstring>

#include <spdlog/spdlog.h>

namespace navsafe {

VecEnv::VecEnv(std::shared_ptr<const Model> model, const VecEnvOptions& opt)
    : model_(std::move(model)), opt_(opt), layout_(MakeObsLayout(*model_)) {
  num_humans_ = opt.num_humans >= 0 ? opt.num_humans : model_->cfg.scenario().num_humans();
  const int n = opt.num_envs;
  envs_.reserve(n);
  for (int i = 0; i < n; ++i) {
    envs_.push_back(std::make_unique<Env>(model_));
    envs_.back()->SetEvaluationMode(opt.evaluation_mode);
  }
  episode_count_.assign(n, 0);
  returns_.assign(n, 0.0);
  obs_.assign(size_t(n) * layout_.size, 0.0f);
  final_obs_.assign(size_t(n) * layout_.size, 0.0f);
  infos_.assign(n, StepInfo());
  final_states_.assign(n, WorldState());
}

Status VecEnv::ResetEnv(int i) {
  const uint64_t index = episode_count_[i] * envs_.size() + i;
  const uint64_t seed = EpisodeSeed(opt_.stream, opt_.base_seed, index);
  auto sc = std::make_shared<Scenario>();
  Status st =
      opt_.benchmark
          ? GenerateBenchmarkScenario(*model_, base_world_, opt_.benchmark_set, seed, sc.get())
          : GenerateRandomScenario(*model_, base_world_, num_humans_, seed, sc.get());
  if (!st.ok()) return st;
  NAVSAFE_RETURN_IF_ERROR(envs_[i]->Reset(sc, seed, index));
  ++episode_count_[i];
  returns_[i] = 0.0;
  std::memcpy(obs_.data() + size_t(i) * layout_.size, envs_[i]->observation(),
              sizeof(float) * layout_.size);
  return Status::Ok();
}

Status VecEnv::ResetAll() {
  if (!base_world_) NAVSAFE_RETURN_IF_ERROR(BuildConfigWorld(*model_, &base_world_));
  for (int i = 0; i < num_envs(); ++i) {
    episode_count_[i] = 0;
    NAVSAFE_RETURN_IF_ERROR(ResetEnv(i));
  }
  return Status::Ok();
}

void VecEnv::Step(const Action* actions) { StepRange(0, num_envs(), actions); }

void VecEnv::StepRange(int begin, int end, const Action* actions) {
  for (int i = begin; i < end; ++i) {
    Env& e = *envs_[i];
    infos_[i] = e.Step(actions[i]);
    returns_[i] += infos_[i].reward.total;
    float* row = obs_.data() + size_t(i) * layout_.size;
    if (!infos_[i].done) {
      std::memcpy(row, e.observation(), sizeof(float) * layout_.size);
      continue;
    }
    std::memcpy(final_obs_.data() + size_t(i) * layout_.size, e.observation(),
                sizeof(float) * layout_.size);
    final_states_[i] = e.state();
    if (on_episode_) on_episode_(i, infos_[i].outcome, returns_[i], e.state().step);
    Status st = ResetEnv(i);
    if (!st.ok()) {
      // Generation failures are configuration errors; keep the env alive by
      // retrying with the next seed rather than stopping the batch.
      spdlog::error("VecEnv: reset of env {} failed: {}", i, st.ToString());
      ++episode_count_[i];
      st = ResetEnv(i);
      if (!st.ok()) spdlog::error("VecEnv: env {} reset failed twice", i);
    }
  }
}

}  // namespace navsafe
