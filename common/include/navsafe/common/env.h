// Env: one simulated episode at a time. Step() is the core's whole physics
// + sensing + reward call: robot kinematics, social force, LiDAR, zones,
// rewards, observation. No DDS, no threads; not thread-safe (one caller per
// Env; different Envs may be stepped concurrently).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "navsafe/common/guidance.h"
#include "navsafe/common/lidar.h"
#include "navsafe/common/model.h"
#include "navsafe/common/observation.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/scenario.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"

namespace navsafe {

// What one step did.
struct StepInfo {
  RewardTerms reward;
  Outcome outcome = Outcome::kRunning;  // kRunning unless the episode ended now
  bool done = false;                    // outcome != kRunning
  bool truncated = false;               // timeout: bootstrap from the final obs
  Action applied;                       // the command actually applied
  bool action_clamped = false;
  bool action_rejected = false;  // NaN/inf: replaced by a stop
  double min_scan_m = 0.0;
  bool laser_collision = false;    // min(O_L) < d_r (decides the outcome)
  bool geometric_contact = false;  // robot disc overlaps a body
};

// Robot unicycle kinematics, exact arc integration over dt. Exposed for tests.
RobotState IntegrateUnicycle(const RobotState& s, const Action& a, double dt);

// Clamps `a` to the model's action box; NaN/inf → stop. Sets the flags.
Action SanitizeAction(const config::RobotConfig& r, const Action& a, bool* clamped, bool* rejected);

class Env {
 public:
  explicit Env(std::shared_ptr<const Model> model);

  // Starts an episode of `scenario`. `seed` drives everything random inside
  // the episode (random waypoints, LiDAR noise).
  Status Reset(std::shared_ptr<const Scenario> scenario, uint64_t seed, uint64_t episode_id);
  // Advances one control step. After a step with done=true the env holds the
  // final state and observation until the next Reset; stepping it again
  // returns done with Outcome::kAborted and changes nothing.
  StepInfo Step(const Action& action);

  // Evaluation uses eval_goal_radius_m (table1: 0.6) when set.
  void SetEvaluationMode(bool eval) { eval_mode_ = eval; }
  double goal_radius_m() const;

  const Model& model() const { return *model_; }
  const ObsLayout& layout() const { return layout_; }
  const WorldState& state() const { return state_; }
  const Scenario& scenario() const { return *scenario_; }
  std::shared_ptr<const Scenario> scenario_ptr() const { return scenario_; }
  // Observation of the current state (layout().size floats).
  const float* observation() const { return obs_.data(); }
  const float* scan() const { return scan_.data(); }
  const std::vector<HumanDerived>& derived() const { return derived_; }
  const EnvCounters& counters() const { return counters_; }
  // The class each true class is described as in this episode's observation
  // (identity unless a class-shuffle ablation is configured).
  int32_t told_class(int32_t class_index) const;
  int32_t max_steps() const;

  // FNV-1a hash over every double of the state (robot, humans, step): the
  // determinism test compares it across runs.
  uint64_t StateHash() const;

 private:
  void Sense();  // scan + derived + observation of state_
  // Distance from p to the nearest static surface or person's body.
  double ClearanceAt(const Vec2& p) const;
  // robot.safety_stop: lowers a->v_mps as little as needed; true if it did.
  bool SafetyStop(Action* a) const;
  std::shared_ptr<const Model> model_;
  ObsLayout layout_;
  Lidar lidar_;
  std::shared_ptr<const Scenario> scenario_;
  WorldState state_;
  Rng rng_;
  std::vector<float> scan_;
  std::vector<float> obs_;
  std::vector<HumanDerived> derived_;
  std::vector<Circle> human_circles_;
  // This episode's class permutation (observation.class_permutation_per_episode);
  // empty = the config's.
  std::vector<int32_t> class_view_;
  // observation.goal_guidance: what the observation's goal features describe.
  GoalGuide guide_;
  EnvCounters counters_;
  bool eval_mode_ = false;
  bool has_episode_ = false;
};

// The straight-to-goal planner (navsafe-sim's, and the floor printed beside
// the crowd suite's results): turns toward the goal at twice the heading
// error and drives at v_max · max(0, cos(error)); blind to people and walls.
Action StraightToGoalAction(const Env& env);

}  // namespace navsafe
