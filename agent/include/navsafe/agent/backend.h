// EnvBackend: what the trainer (and the evaluation runner) needs from a
// batch of environments, whatever runs them: in this process over
// navsafe::VecEnv (InProcessBackend, below), or a remote simulation server
// over DDS (a separate implementation against this interface).
//
// Contract for implementers:
//  * Observations are flat float arrays laid out by layout() (see
//    navsafe/common/observation.h), num_envs() rows of layout().size.
//  * Step() takes one physical action per env (units of the profile's
//    action box, action_box()). Every env that finished its episode in this
//    step is reset at once (auto-reset): obs() then holds the first
//    observation of its next episode, result(i).done is true and
//    final_obs(i) holds the last observation of the finished episode.
//  * result(i).truncated marks an episode cut by the time limit (the
//    learner bootstraps from V(final_obs)); success, collision and error are
//    terminations (no bootstrap).
//  * result(i).valid = false marks a transition whose applied action was
//    NOT the policy's (e.g. a server substituted a stop after a late or
//    malformed command). The learner drops such transitions from its loss.
//  * SetNumHumans(n) applies from each env's next episode on (curriculum).
//  * Errors (lost connection, config mismatch) are returned as Status, never
//    thrown; after an error the trainer stops.
// Thread-safety: a backend is driven by one thread (it may use more inside).
#pragma once

#include <memory>
#include <vector>

#include "navsafe/agent/parallel.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"
#include "navsafe/common/vec_env.h"

namespace navsafe {
namespace agent {

// Result of one step of one env.
struct EnvStepResult {
  RewardTerms reward;                   // every term separately, and the total
  Outcome outcome = Outcome::kRunning;  // kRunning unless the episode ended now
  bool done = false;                    // the episode ended at this step
  bool truncated = false;               // ended by the time limit (bootstrap)
  bool valid = true;                    // the policy's action was applied
  double applied_v_mps = 0.0;           // linear velocity actually applied
  double applied_w_radps = 0.0;         // angular velocity actually applied
};

class EnvBackend {
 public:
  virtual ~EnvBackend() = default;

  virtual int num_envs() const = 0;
  virtual const ObsLayout& layout() const = 0;
  virtual ActionBox action_box() const = 0;

  // Starts a fresh episode in every env; obs() is valid afterwards.
  virtual Status Reset() = 0;
  // Applies actions[i] to env i (num_envs() actions), auto-resetting every
  // env whose episode ended.
  virtual Status Step(const Action* actions) = 0;

  // [num_envs × layout().size], row-major: the observations to act on.
  virtual const float* obs() const = 0;
  virtual const EnvStepResult& result(int i) const = 0;
  // Last observation of env i's finished episode (valid when result(i).done).
  virtual const float* final_obs(int i) const = 0;

  // Humans per episode from each env's next episode on.
  virtual void SetNumHumans(int n) = 0;
  virtual int num_humans() const = 0;
};

// EnvBackend over navsafe::VecEnv in this process. Stepping is split in two
// halves run on Parallel2's two threads (VecEnv::StepRange on disjoint
// ranges) when `par` is enabled; episodes are seeded by the VecEnv, so
// results do not depend on the threading. Every transition is valid.
class InProcessBackend : public EnvBackend {
 public:
  // `par` may be null (one thread); not owned, must outlive the backend.
  InProcessBackend(std::shared_ptr<const Model> model, const VecEnvOptions& opt, Parallel2* par);

  int num_envs() const override { return vec_.num_envs(); }
  const ObsLayout& layout() const override { return vec_.layout(); }
  ActionBox action_box() const override { return box_; }
  Status Reset() override;
  Status Step(const Action* actions) override;
  const float* obs() const override { return vec_.obs(); }
  const EnvStepResult& result(int i) const override { return results_[i]; }
  const float* final_obs(int i) const override { return vec_.final_obs(i); }
  void SetNumHumans(int n) override { vec_.SetNumHumans(n); }
  int num_humans() const override { return vec_.num_humans(); }

  VecEnv& vec_env() { return vec_; }
  const VecEnv& vec_env() const { return vec_; }

 private:
  std::shared_ptr<const Model> model_;
  VecEnv vec_;
  Parallel2* par_;
  ActionBox box_;
  std::vector<EnvStepResult> results_;
};

}  // namespace agent
}  // namespace navsafe
