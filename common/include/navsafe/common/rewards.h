// Rewards (SPEC §5): R_base = r_s + r_c + r_p; R_static = R_base + r_sz;
// R_dynamic = R_base + r_dz; optional table1 near-obstacle penalty. Every
// term is returned separately. Pure functions; thread-safe.
#pragma once

#include <vector>

#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"

namespace navsafe {

// What the reward of one step depends on, per human.
struct HumanZoneInput {
  double d_ah_m = 0.0;          // centre distance robot–human
  double d_sz_m = 0.0;          // the class's static zone radius
  bool in_static = false;       // d_ah < d_sz
  bool in_dynamic = false;      // robot centre inside the dynamic zone
  double d_c_m = 0.0;           // d_ah − r_a − R
  double d_dz_m = 0.0;          // dynamic zone radius
  double human_radius_m = 0.0;  // R
};

struct RewardInput {
  double prev_goal_dist_m = 0.0;
  double goal_dist_m = 0.0;
  double t_norm = 0.0;  // step / max_steps ∈ [0, 1]
  bool arrived = false;
  bool collided = false;  // laser rule
  double min_scan_m = 1e9;
  double collision_distance_m = 0.3;  // d_r
};

// The progress term alone: w_p(t), w_s or w_n.
double ProgressReward(const config::RewardConfig& r, double prev_goal_dist_m, double goal_dist_m,
                      double t_norm);
// r_sz for one human inside its static zone: k_sz · e^(1 − d_ah/d_sz).
double StaticZoneReward(const config::RewardConfig& r, double d_ah_m, double d_sz_m);
// r_dz for one human inside its dynamic zone: −s · (1 − d_c/(d_dz − R)).
double DynamicZoneReward(const config::RewardConfig& r, double d_c_m, double d_dz_m,
                         double human_radius_m);

RewardTerms ComputeReward(const config::RewardConfig& r, const RewardInput& in,
                          const std::vector<HumanZoneInput>& humans);

}  // namespace navsafe
