// PPO (Schulman et al. 2017) with GAE (Schulman et al. 2016): the rollout
// buffer, advantage estimation, the clipped-surrogate loss with its hand
// derived gradient, and the minibatch/epoch update with Adam.
//
// Actions live in the normalised space: u ~ N(mean, exp(log_std)²), the env
// gets clip(u, −1, 1) mapped affinely to the action box (see policy.h), and
// log-probabilities are those of the unclipped u.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/adam.h"
#include "navsafe/agent/parallel.h"
#include "navsafe/agent/policy_net.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/types.h"

namespace navsafe {
namespace agent {

// One rollout of T steps × N envs. Sample (t, i) lives at index t·N + i.
// Not thread-safe.
struct RolloutBuffer {
  int T = 0, N = 0, obs_dim = 0;
  std::vector<float> obs;      // [T·N × obs_dim], normalised when collected
  std::vector<float> actions;  // [T·N × 2], unclipped u
  std::vector<float> logp;     // log π_old(u | obs)
  std::vector<float> values;   // V_old(obs)
  std::vector<float> rewards;
  std::vector<uint8_t> terminated;  // episode ended by success/collision/error at this step
  std::vector<uint8_t> truncated;   // episode ended by the time limit at this step
  std::vector<uint8_t> valid;       // the env applied the policy's action (else: no loss)
  std::vector<float> bootstrap;     // V(final obs) of a truncated step, else 0
  std::vector<float> last_values;   // [N] V(obs after step T−1)
  std::vector<float> advantages;    // ComputeGae
  std::vector<float> returns;       // advantages + values

  void Resize(int T, int N, int obs_dim);
  size_t index(int t, int i) const { return size_t(t) * size_t(N) + size_t(i); }
  float* obs_row(size_t idx) { return obs.data() + idx * size_t(obs_dim); }
  const float* obs_row(size_t idx) const { return obs.data() + idx * size_t(obs_dim); }
  int size() const { return T * N; }
};

// What the learner stores for one env step: its reward and how the episode
// ended, read through ppo.timeout_terminates / timeout_reward. `truncated`
// is the env's flag (the time limit, or an aborted DDS slot).
struct LearnerStep {
  float reward = 0.0f;
  bool terminated = false;  // no bootstrap: next value 0
  bool truncated = false;   // bootstrap from V(final obs)
};
LearnerStep ReadStep(const pb::PpoConfig& ppo, double reward, bool done, bool truncated,
                     Outcome outcome);

// GAE(γ, λ), per env backwards in time:
//   next = V(t+1) (or last_values at t = T−1); at an episode end next =
//   bootstrap (truncated) or 0 (terminated), and the λ-chain restarts;
//   δ_t = r_t + γ·next − V_t;  A_t = δ_t + γλ·(1 − done_t)·A_{t+1}.
// Invalid transitions stay in the chain (the env did move); they are only
// left out of the loss.
void ComputeGae(double gamma, double lambda, RolloutBuffer* buf);

// log N(u; mean, diag(exp(log_std))²) summed over the action dims.
template <typename T>
T GaussianLogProb(const T* u, const T* mean, const T* log_std, int dim);
// Entropy of that Gaussian.
template <typename T>
T GaussianEntropy(const T* log_std, int dim);

struct PpoLossStats {
  double loss = 0, policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
};

// Per-minibatch inputs, column-major views of M samples.
template <typename T>
struct PpoLossInput {
  const T* actions = nullptr;     // [2 × M]
  const T* old_logp = nullptr;    // [M]
  const T* advantages = nullptr;  // [M], already normalised if wanted
  const T* returns = nullptr;     // [M]
  const T* old_values = nullptr;  // [M] (value clipping)
  int M = 0;
  // Sums are divided by this (the whole minibatch's size when a minibatch is
  // split across threads; M otherwise).
  double denom = 0;
};

template <typename T>
struct PpoScratch {
  typename PolicyNet<T>::Workspace ws;
  MatX<T> d_mean, d_value;
};

// L = −mean(min(r·A, clip(r, 1±ε)·A)) + c_v·mean((V − R)²) − c_e·H, with
// r = exp(log π − log π_old); the value term is max((V−R)², (V_clip−R)²)
// when clip_value. Runs the forward pass and, when `backward`, accumulates
// dL/dθ into net->params() (the caller zeroes them). Stats are sums / denom.
template <typename T>
double PpoLossGrad(const pb::PpoConfig& cfg, PolicyNet<T>* net, const ConstRef<T>& obs,
                   const PpoLossInput<T>& in, bool backward, PpoScratch<T>* scratch,
                   PpoLossStats* stats);

struct PpoUpdateStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  double grad_norm = 0;           // mean pre-clip global norm
  double explained_variance = 0;  // 1 − Var(R − V)/Var(R) over the buffer
  double learning_rate = 0;
  int minibatches = 0;
  int epochs = 0;   // epochs run (target_kl may stop early)
  int samples = 0;  // valid samples trained on
};

// Runs epochs × minibatches of Adam steps on a filled buffer (after
// ComputeGae). A minibatch is computed as micro-batches of 256 samples
// whose gradients accumulate (cache-friendly; same maths). With an enabled
// Parallel2 the micro-batches alternate between the two threads (the odd
// ones on a shadow copy of the network whose gradients are then added),
// which changes the float summation order but not the maths. Not thread-safe; owns its
// scratch buffers (no allocation per minibatch once sized).
class PpoUpdater {
 public:
  // `par` may be null (one thread); not owned.
  PpoUpdater(const pb::PpoConfig& cfg, PolicyNet<float>* net, Parallel2* par = nullptr);

  // `log_std_cap`: after every Adam step the policy's log-std is clamped to
  // at most this (see ScheduleAt; +inf = no cap).
  PpoUpdateStats Update(const RolloutBuffer& buf, double lr, Rng* rng,
                        double log_std_cap = std::numeric_limits<double>::infinity());
  // One minibatch (forward, loss, backward, clip, Adam) on buffer samples
  // `idx[0..m)`; exposed for the benchmark.
  PpoLossStats Minibatch(const RolloutBuffer& buf, const int* idx, int m, double lr,
                         double* grad_norm);

  Adam& adam() { return adam_; }
  const Adam& adam() const { return adam_; }

 private:
  pb::PpoConfig cfg_;
  PolicyNet<float>* net_;
  Parallel2* par_;
  std::unique_ptr<PolicyNet<float>> shadow_;  // second thread's gradients
  Adam adam_;
  PpoScratch<float> scratch_, scratch2_;
  MatX<float> obs_, act_;
  VecX<float> old_logp_, adv_, ret_, old_v_;
  std::vector<int> order_;
  double log_std_cap_ = std::numeric_limits<double>::infinity();
};

// The optimiser schedule of one update at run progress `done` = env steps
// before the update ÷ the run's total steps (clamped to [0, 1]): the learning
// rate, linearly annealed to 0 when anneal_lr, and the log-std cap, +inf when
// ppo.log_std_cap is unset, else moving linearly from log_std_cap (done = 0)
// to log_std_cap_final (done = 1; equal to log_std_cap when unset). The
// in-process trainer and the distributed learner share it.
struct PpoSchedule {
  double learning_rate = 0;
  double log_std_cap = std::numeric_limits<double>::infinity();
};
PpoSchedule ScheduleAt(const pb::PpoConfig& p, double done);

}  // namespace agent
}  // namespace navsafe
