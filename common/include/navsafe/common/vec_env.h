// VecEnv: a batch of independent Envs with automatic reset and seeded
// episode streams. Episode k of env i gets seed EpisodeSeed(stream, base,
// k·num_envs + i), so a batch is reproducible whatever the stepping order or
// threading. Not thread-safe as a whole; StepRange() on disjoint ranges may
// run concurrently (that is how the trainer uses 2 cores).
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "navsafe/common/env.h"

namespace navsafe {

struct VecEnvOptions {
  int num_envs = 16;
  uint64_t base_seed = 1;
  SeedStream stream = SeedStream::kTraining;
  // Humans per random episode; -1 = the config's scenario.num_humans.
  int num_humans = -1;
  // Benchmark set generation (SPEC §8) instead of the config's generator.
  bool benchmark = false;
  BenchmarkSet benchmark_set;
  bool evaluation_mode = false;  // eval goal radius
};

class VecEnv {
 public:
  VecEnv(std::shared_ptr<const Model> model, const VecEnvOptions& opt);

  Status ResetAll();
  // Steps every env with actions[i]; a finished env's final observation is
  // saved (final_obs) and it is reset to its next episode at once, so obs()
  // always holds observations to act on.
  void Step(const Action* actions);
  void StepRange(int begin, int end, const Action* actions);

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int obs_dim() const { return layout_.size; }
  const ObsLayout& layout() const { return layout_; }
  // [num_envs × obs_dim] row-major: the observations to act on.
  const float* obs() const { return obs_.data(); }
  // Final observation of env i's last episode (valid when info(i).done).
  const float* final_obs(int i) const { return final_obs_.data() + size_t(i) * layout_.size; }
  const StepInfo& info(int i) const { return infos_[i]; }
  // Final ground truth of env i's finished episode (valid when info(i).done).
  const WorldState& final_state(int i) const { return final_states_[i]; }
  Env& env(int i) { return *envs_[i]; }
  const Env& env(int i) const { return *envs_[i]; }

  // Curriculum: humans per episode from the next reset of each env on.
  void SetNumHumans(int n) { num_humans_ = n; }
  int num_humans() const { return num_humans_; }
  // Called on every episode end (env index, outcome, episode return, steps).
  using EpisodeCallback = std::function<void(int, Outcome, double, int)>;
  void SetEpisodeCallback(EpisodeCallback cb) { on_episode_ = std::move(cb); }

 private:
  Status ResetEnv(int i);
  std::shared_ptr<const Model> model_;
  VecEnvOptions opt_;
  ObsLayout layout_;
  std::shared_ptr<const StaticWorld> base_world_;
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<uint64_t> episode_count_;
  std::vector<double> returns_;
  std::vector<float> obs_, final_obs_;
  std::vector<StepInfo> infos_;
  std::vector<WorldState> final_states_;
  int num_humans_ = 7;
  EpisodeCallback on_episode_;
};

}  // namespace navsafe
