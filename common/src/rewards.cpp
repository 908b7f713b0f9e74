// Rewards (SPEC §5). Every term is computed and returned separately.
//
// Conventions fixed here:
// - The progress term r_p is paid on every step, arrival and collision steps
//   included (the authors' reward calculator adds it unconditionally).
// - The near-obstacle term (table1) is −|near_obstacle_penalty| whenever
//   min(O_L) < near_obstacle_factor · d_r, collision steps included; 0 turns
//   it off. The sign of the config value is ignored, so both "0.15" and
//   "-0.15" mean a penalty of 0.15 per step (table1 writes -0.15).
// - r_sz is reported only for REWARD_STATIC and r_dz only for REWARD_DYNAMIC;
//   the other variant's zone term stays 0.
// - PROGRESS_DISTANCE pays progress_distance_gain · d, plus w_n when the
//   robot moved away (d < −ε), as the config comment states, minus
//   |distance_step_cost| on every step (the sign is ignored, as above).
#include "navsafe/common/rewards.h"

#include <cmath>

namespace navsafe {

double ProgressReward(const config::RewardConfig& r, double prev_goal_dist_m, double goal_dist_m,
                      double t_norm) {
  const double d = prev_goal_dist_m - goal_dist_m;
  const double eps = r.progress_epsilon_m();
  if (r.progress_mode() == config::PROGRESS_DISTANCE) {
    double reward = r.progress_distance_gain() * d - std::fabs(r.distance_step_cost());
    if (d < -eps) reward += r.progress_negative();
    return reward;
  }
  if (d > eps) return r.progress_scale() * std::exp(1.0 - t_norm);
  if (std::fabs(d) <= eps) return r.progress_still();
  return r.progress_negative();  // d < −ε, or NaN
}

double StaticZoneReward(const config::RewardConfig& r, double d_ah_m, double d_sz_m) {
  if (!(d_sz_m > 0.0)) return 0.0;  // no zone
  return r.k_sz() * std::exp(1.0 - d_ah_m / d_sz_m);
}

double DynamicZoneReward(const config::RewardConfig& r, double d_c_m, double d_dz_m,
                         double human_radius_m) {
  const double span = d_dz_m - human_radius_m;
  // A zone no larger than the body (malformed class): the full penalty, as
  // at contact (d_c = 0).
  if (!(span > 0.0)) return -r.dz_scale();
  return -r.dz_scale() * (1.0 - d_c_m / span);
}

RewardTerms ComputeReward(const config::RewardConfig& r, const RewardInput& in,
                          const std::vector<HumanZoneInput>& humans) {
  RewardTerms t;
  if (in.arrived) t.arrival = r.arrival();
  if (in.collided) t.collision = r.collision();
  t.progress = ProgressReward(r, in.prev_goal_dist_m, in.goal_dist_m, in.t_norm);

  if (r.variant() == config::REWARD_STATIC) {
    for (const HumanZoneInput& h : humans) {
      if (h.in_static) t.static_zone += StaticZoneReward(r, h.d_ah_m, h.d_sz_m);
    }
  } else if (r.variant() == config::REWARD_DYNAMIC) {
    for (const HumanZoneInput& h : humans) {
      if (h.in_dynamic) t.dynamic_zone += DynamicZoneReward(r, h.d_c_m, h.d_dz_m, h.human_radius_m);
    }
  }

  const double penalty = std::fabs(r.near_obstacle_penalty());
  if (penalty > 0.0 && in.min_scan_m < r.near_obstacle_factor() * in.collision_distance_m) {
    t.near_obstacle = -penalty;
  }

  t.total = t.arrival + t.collision + t.progress + t.static_zone + t.dynamic_zone + t.near_obstacle;
  return t;
}

}  // namespace navsafe
