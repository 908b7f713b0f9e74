// A tiny EnvBackend for learner tests: a point in the plane that must reach
// a random goal. The action box is [−1, 1]²: Action.v_mps is the x
// velocity and Action.w_radps the y velocity [units/s], dt = 0.1. Reward:
// 2 × progress toward the goal per step, +1 on arrival (‖p − g‖ < 0.1,
// terminal), −1 on leaving the [−1.5, 1.5]² box (terminal), timeout after
// max_steps (truncated). Observation: the robot block carries g − p, p and
// t/max_steps; scan and humans are constant/empty.
#pragma once

#include <cmath>
#include <vector>

#include "navsafe/agent/backend.h"
#include "test_util.h"

namespace navsafe {
namespace agent {
namespace testing {

class ToyBackend : public EnvBackend {
 public:
  struct Options {
    int num_envs = 16;
    int max_steps = 50;
    uint64_t seed = 1;
    // Every k-th step of every env is flagged invalid (0 = never).
    int invalid_every = 0;
    // Episodes end with success after one step, whatever the action.
    bool always_succeed = false;
  };

  explicit ToyBackend(const Options& o) : o_(o), layout_(MakeLayout(4, 3, 2)) {
    const int n = o_.num_envs;
    px_.assign(n, 0);
    py_.assign(n, 0);
    gx_.assign(n, 0);
    gy_.assign(n, 0);
    t_.assign(n, 0);
    steps_total_.assign(n, 0);
    episodes_.assign(n, 0);
    obs_.assign(size_t(n) * layout_.size, 0.0f);
    final_.assign(size_t(n) * layout_.size, 0.0f);
    results_.assign(n, EnvStepResult());
  }

  int num_envs() const override { return o_.num_envs; }
  const ObsLayout& layout() const override { return layout_; }
  ActionBox action_box() const override {
    ActionBox b;
    b.v_min_mps = -1;
    b.v_max_mps = 1;
    b.w_min_radps = -1;
    b.w_max_radps = 1;
    return b;
  }
  Status Reset() override {
    for (int i = 0; i < o_.num_envs; ++i) {
      episodes_[i] = 0;
      ResetEnv(i);
    }
    return Status::Ok();
  }
  Status Step(const Action* a) override {
    for (int i = 0; i < o_.num_envs; ++i) {
      EnvStepResult& r = results_[i];
      r = EnvStepResult();
      const double d0 = Dist(i);
      px_[i] += 0.1 * a[i].v_mps;
      py_[i] += 0.1 * a[i].w_radps;
      ++t_[i];
      ++steps_total_[i];
      const double d1 = Dist(i);
      r.reward.progress = 2.0 * (d0 - d1);
      r.applied_v_mps = std::hypot(a[i].v_mps, a[i].w_radps);
      r.valid = !(o_.invalid_every > 0 && steps_total_[i] % o_.invalid_every == 0);
      if (d1 < 0.1 || o_.always_succeed) {
        r.reward.arrival = 1.0;
        r.outcome = Outcome::kSuccess;
      } else if (std::abs(px_[i]) > 1.5 || std::abs(py_[i]) > 1.5) {
        r.reward.collision = -1.0;
        r.outcome = Outcome::kCollision;
      } else if (t_[i] >= o_.max_steps) {
        r.outcome = Outcome::kTimeout;
        r.truncated = true;
      }
      r.reward.total = r.reward.progress + r.reward.arrival + r.reward.collision;
      r.done = r.outcome != Outcome::kRunning;
      WriteObs(i, obs_.data() + size_t(i) * layout_.size);
      if (r.done) {
        std::copy_n(obs_.data() + size_t(i) * layout_.size, layout_.size,
                    final_.data() + size_t(i) * layout_.size);
        ResetEnv(i);
      }
    }
    return Status::Ok();
  }
  const float* obs() const override { return obs_.data(); }
  const EnvStepResult& result(int i) const override { return results_[i]; }
  const float* final_obs(int i) const override { return final_.data() + size_t(i) * layout_.size; }
  void SetNumHumans(int n) override {
    num_humans_ = n;
    humans_history_.push_back(n);
  }
  int num_humans() const override { return num_humans_; }
  const std::vector<int>& humans_history() const { return humans_history_; }

 private:
  double Dist(int i) const { return std::hypot(gx_[i] - px_[i], gy_[i] - py_[i]); }
  void ResetEnv(int i) {
    Rng rng(MixSeed(o_.seed, uint64_t(episodes_[i]) * 1000003ULL + uint64_t(i)));
    ++episodes_[i];
    do {
      px_[i] = rng.Uniform(-1, 1);
      py_[i] = rng.Uniform(-1, 1);
      gx_[i] = rng.Uniform(-1, 1);
      gy_[i] = rng.Uniform(-1, 1);
    } while (Dist(i) < 0.5);
    t_[i] = 0;
    WriteObs(i, obs_.data() + size_t(i) * layout_.size);
  }
  void WriteObs(int i, float* o) const {
    for (int j = 0; j < layout_.size; ++j) o[j] = 0.0f;
    for (int j = 0; j < layout_.num_beams; ++j) o[layout_.scan_offset + j] = 1.0f;
    float* r = o + layout_.robot_offset;
    r[0] = float(gx_[i] - px_[i]);
    r[1] = float(gy_[i] - py_[i]);
    r[2] = float(px_[i]);
    r[3] = float(py_[i]);
    r[4] = float(t_[i]) / float(o_.max_steps);
  }

  Options o_;
  ObsLayout layout_;
  std::vector<double> px_, py_, gx_, gy_;
  std::vector<int> t_;
  std::vector<int64_t> steps_total_, episodes_;
  std::vector<float> obs_, final_;
  std::vector<EnvStepResult> results_;
  int num_humans_ = 1;
  std::vector<int> humans_history_;
};

// A small raw-variant agent config for the toy task.
inline pb::AgentConfig ToyAgentConfig(int num_envs) {
  pb::AgentConfig cfg;
  cfg.set_variant(pb::VARIANT_RAW);
  auto* n = cfg.mutable_network();
  n->add_lidar_sizes(8);
  n->add_shared_sizes(32);
  n->add_mlp_sizes(8);
  auto* p = cfg.mutable_ppo();
  p->set_num_envs(num_envs);
  p->set_rollout_steps(64);
  p->set_minibatch_size(256);
  p->set_epochs(4);
  p->set_learning_rate(1e-3);
  p->set_entropy_coef(0.0);
  p->set_gamma(0.98);
  cfg.mutable_trainer()->set_threads(1);
  cfg.mutable_trainer()->set_seed(3);
  return cfg;
}

// Deterministic success rate of `policy` over `episodes` fresh toy episodes.
inline double ToySuccessRate(Policy* policy, int episodes, uint64_t seed) {
  ToyBackend::Options o;
  o.num_envs = 20;
  o.seed = seed;
  ToyBackend env(o);
  env.Reset();
  std::vector<Action> a(o.num_envs);
  std::vector<int> counted(o.num_envs, 0);
  const int per_env = episodes / o.num_envs;
  int done = 0, success = 0;
  while (done < per_env * o.num_envs) {
    policy->Act(env.obs(), o.num_envs, true, nullptr, env.action_box(), a.data(), nullptr);
    env.Step(a.data());
    for (int i = 0; i < o.num_envs; ++i) {
      if (!env.result(i).done || counted[i] >= per_env) continue;
      ++counted[i];
      ++done;
      if (env.result(i).outcome == Outcome::kSuccess) ++success;
    }
  }
  return double(success) / done;
}

}  // namespace testing
}  // namespace agent
}  // namespace navsafe
