// Trainer: PPO training over any EnvBackend. Collects rollouts of
// rollout_steps × num_envs transitions with the current policy (normaliser
// updated on every acted-on observation), computes GAE (timeouts bootstrap
// from V(final obs)), runs the PPO update, drives the curriculum by the
// episodes' outcomes, logs one JSON line per update (out_dir/train_log.jsonl)
// and a progress line on stderr, and writes checkpoints atomically.
//
// Resume restores weights, normaliser, Adam moments, counters, the RNG and
// the curriculum stage; the envs start fresh episodes (a new base seed
// derived from the update count, see ResumeEnvSeed()), so a resumed run is
// not bit-identical to an uninterrupted one.
//
// Thread-safety: not thread-safe; one thread drives a Trainer (it uses the
// Parallel2 it is given for inference, and the backend may use it too).
#pragma once

#include <atomic>
#include <cstdint>
#include <fstream>
#include <functional>
#include <memory>
#include <string>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/backend.h"
#include "navsafe/agent/policy.h"
#include "navsafe/agent/ppo.h"
#include "navsafe/common/curriculum.h"
#include "navsafe/common/rng.h"
#include "navsafe/config.pb.h"

namespace navsafe {
namespace agent {

struct TrainerOptions {
  pb::AgentConfig agent;  // variant applied (ApplyVariant) and validated
  config::EnvConfig env;  // the config the backend runs; saved in checkpoints
  std::string out_dir;    // logs and checkpoints; empty = write nothing
  bool progress = true;   // progress line on stderr
  // When set and it becomes true (e.g. from a signal handler), Train()
  // finishes the current update, writes latest.ckpt and returns Ok.
  const std::atomic<bool>* stop = nullptr;
};

// What one update did (also the JSON log line).
struct UpdateLog {
  int64_t update = 0;
  int64_t env_steps = 0;
  double elapsed_s = 0;    // since Train() started
  double steps_per_s = 0;  // this update (rollout + learning)
  double rollout_s = 0, learn_s = 0;
  double eta_s = 0;
  int stage = 0;
  int num_humans = 0;
  // Episodes that ended during this rollout.
  int episodes = 0;
  double success_rate = 0, collision_rate = 0, timeout_rate = 0;
  double mean_return = 0, mean_episode_steps = 0;
  // Per-step means over the rollout.
  RewardTerms reward;
  double mean_speed_mps = 0;
  int64_t invalid_transitions = 0;
  int64_t rejected_obs = 0;  // observations with a non-finite entry (read as 0)
  PpoUpdateStats ppo;
  double log_std[2] = {0, 0};

  std::string ToJson() const;
};

// Running sums over one rollout (one process's, or all workers' fragments).
// Finish() writes the UpdateLog's per-step means and, over log->episodes
// episodes, its rates and episode means.
struct RolloutTally {
  RewardTerms sum;
  double speed = 0, steps = 0;
  double successes = 0, collisions = 0, timeouts = 0;
  double episode_return = 0, episode_steps = 0;

  void AddEpisode(Outcome outcome, bool truncated, double ret, double len) {
    successes += outcome == Outcome::kSuccess;
    collisions += outcome == Outcome::kCollision;
    timeouts += outcome == Outcome::kTimeout || truncated;
    episode_return += ret;
    episode_steps += len;
  }
  void Finish(UpdateLog* log) const;
};

// Base seed of the envs of a run resumed after `updates` updates.
uint64_t ResumeEnvSeed(uint64_t seed, int64_t updates);

class Trainer {
 public:
  // `backend` and `par` are not owned and must outlive the trainer; `par`
  // may be null (one thread).
  Trainer(const TrainerOptions& opt, EnvBackend* backend, Parallel2* par);

  // Builds a freshly initialised policy (seeded by agent.trainer.seed).
  Status Init();
  // Restores a checkpoint written by this trainer (call after Init, before
  // the first update). A checkpoint for another variant, network or
  // observation layout is rejected with a Status naming the difference.
  Status Resume(const std::string& path);
  // Warm start: the policy's weights and normaliser, and the curriculum
  // stage, from another run's checkpoint whose network has the same layout
  // (e.g. a dz policy for an sz run: the variant and the rewards may
  // differ). The optimiser, the counters and the RNG start fresh. Call after
  // Init(), before Train(); not together with Resume().
  Status InitFrom(const std::string& path);
  // Runs updates until env_steps() ≥ total_steps (≤ 0: the config's),
  // writing checkpoints per the config and a final one.
  Status Train(int64_t total_steps = 0);
  // One rollout + update.
  Status RunUpdate(UpdateLog* log);

  Status SaveCheckpoint(const std::string& path) const;
  void ToCheckpoint(pb::Checkpoint* ckpt) const;

  void SetUpdateCallback(std::function<void(const UpdateLog&)> cb) { on_update_ = std::move(cb); }
  Policy& policy() { return *policy_; }
  int64_t env_steps() const { return env_steps_; }
  int64_t updates() const { return updates_; }
  int64_t episodes() const { return episodes_; }
  const Curriculum& curriculum() const { return *curriculum_; }
  const PpoUpdater& updater() const { return *updater_; }

 private:
  Status Start();
  Status Collect(UpdateLog* log);
  void PrintProgress(const UpdateLog& log, int64_t total) const;

  TrainerOptions opt_;
  EnvBackend* backend_;
  Parallel2* par_;
  std::unique_ptr<Policy> policy_;
  std::unique_ptr<PpoUpdater> updater_;
  std::unique_ptr<Curriculum> curriculum_;
  RolloutBuffer buf_;
  Rng rng_;
  int64_t env_steps_ = 0, updates_ = 0, episodes_ = 0;
  int64_t total_steps_ = 0;
  bool started_ = false;
  double train_start_s_ = 0;
  int64_t steps_at_start_ = 0;
  // Per-env running episode return and length.
  std::vector<double> ep_return_;
  std::vector<int> ep_steps_;
  std::vector<Action> actions_;
  PolicyOutput out_;
  std::vector<float> tmp_obs_, tmp_val_;
  std::vector<int> trunc_;
  std::ofstream log_file_;
  std::function<void(const UpdateLog&)> on_update_;
};

}  // namespace agent
}  // namespace navsafe
