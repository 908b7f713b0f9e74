// Policy: the normaliser + network + Gaussian action head as one object,
// used for acting (training rollouts, evaluation, the DDS client) and saved
// in checkpoints.
//
// Action mapping (SPEC §7 trap "a Gaussian clipped at v = 0"): the network
// outputs the mean of u ∈ R² in a normalised space; u is sampled (or the
// mean is taken when deterministic), clipped to [−1, 1] per dimension and
// mapped affinely onto the action box: v = v_min + (u₀+1)/2·(v_max − v_min),
// w likewise. PPO's log-probability is that of the unclipped u.
//
// The deterministic action is, by default, the clipped mean (SPEC §8). With
// DeterministicAction::kExpected it is the expected *executed* action
// E[clip(u, −1, 1)] under the Gaussian: a mean below −1 (v = 0) with the
// spread of a sampled policy that still moves now and then gives a slow
// creep instead of a standstill (docs/evaluation.md).
//
// Thread-safety: not thread-safe; one Policy per acting thread (the batch
// is split across Parallel2's two threads internally when one is set).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/normalizer.h"
#include "navsafe/agent/parallel.h"
#include "navsafe/agent/policy_net.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"

namespace navsafe {
namespace agent {

struct ActionBox {
  double v_min_mps = 0.0;
  double v_max_mps = 0.6;
  double w_min_radps = -0.5235987755982988;
  double w_max_radps = 0.5235987755982988;
};
ActionBox ActionBoxFrom(const config::RobotConfig& robot);
// clip(u, −1, 1) mapped affinely onto the box.
Action MapAction(const ActionBox& box, float u0, float u1);
// E[clip(u, −1, 1)] for u ~ N(mu, sigma²) (sigma ≤ 0: the clipped mu).
double ExpectedClipped(double mu, double sigma);

// Per-sample outputs of one Act() call (sized by Act()).
struct PolicyOutput {
  std::vector<float> u;      // [n × 2] unclipped actions in the normalised space
  std::vector<float> logp;   // [n] log π(u | obs)
  std::vector<float> value;  // [n] V(obs)
};

class Policy {
 public:
  Policy(const pb::AgentConfig& cfg, const ObsLayout& layout);

  // Network initialisation (seeded); resets the normaliser.
  void Init(uint64_t seed);
  // Splits batched inference across `par`'s two threads (nullptr: one).
  void SetParallel(Parallel2* par) { par_ = par; }

  const pb::AgentConfig& config() const { return cfg_; }
  const NetSpec& spec() const { return net_.spec(); }
  const ObsLayout& layout() const { return net_.spec().layout; }
  PolicyNet<float>& net() { return net_; }
  const PolicyNet<float>& net() const { return net_; }
  ObsNormalizer& normalizer() { return norm_; }
  const ObsNormalizer& normalizer() const { return norm_; }

  enum class DeterministicAction { kMean, kExpected };
  void set_deterministic_action(DeterministicAction a) { det_action_ = a; }
  DeterministicAction deterministic_action() const { return det_action_; }

  // Raw observations rows [n × obs_dim]: normalises with the current
  // (frozen) statistics, then ActNormalized(). `rng` may be null when
  // deterministic. `out` may be null.
  void Act(const float* raw_obs, int n, bool deterministic, Rng* rng, const ActionBox& box,
           Action* actions, PolicyOutput* out);
  // Same on already normalised observations (the trainer normalises into
  // its rollout buffer). Gaussian noise is drawn on the calling thread in
  // sample order, so results do not depend on threading.
  void ActNormalized(const float* norm_obs, int n, bool deterministic, Rng* rng,
                     const ActionBox& box, Action* actions, PolicyOutput* out);
  // V(obs) of normalised observations.
  void Values(const float* norm_obs, int n, float* values);

 private:
  void ForwardSplit(const float* norm_obs, int n);
  pb::AgentConfig cfg_;
  PolicyNet<float> net_;
  ObsNormalizer norm_;
  DeterministicAction det_action_ = DeterministicAction::kMean;
  Parallel2* par_ = nullptr;
  typename PolicyNet<float>::Workspace ws_[2];
  std::vector<float> norm_buf_;
  int split_ = 0;  // samples in ws_[0] after ForwardSplit (the rest in ws_[1])
};

// "mean" or "expected" (the --action flag of navsafe-agent run and
// navsafe-bench-policy).
Status ParseDeterministicAction(const std::string& name, Policy::DeterministicAction* out);

}  // namespace agent
}  // namespace navsafe
