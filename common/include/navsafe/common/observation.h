// Observation (SPEC §6) as one flat float array per env. Layout (see
// docs/observation.md), offsets from ObsLayout:
//   scan     [num_beams]                 ranges [m], beam 0 at first_beam_rad
//   humans   [max_humans × human_dim]    nearest first; per slot:
//            0 p̃x, 1 p̃y   position in the robot frame [m] (x forward)
//            2 ṽx, 3 ṽy   velocity in the robot frame [m/s]
//            4 r_h        body radius [m]
//            5 d_ah       centre distance [m]
//            6 r_z        zone radius [m] (static d_sz or dynamic d_dz)
//            7 r_a + r_z  [m]
//            8.. one-hot class over class_capacity
//            padded slots are all zeros
//   mask     [max_humans]                1 = real human, 0 = padded slot
//   robot    [robot_dim = 10]            d_ag, p_x, p_y, v_lin, v_ang, r_a,
//                                        goal_phi [rad], cos, sin, t_norm
// "No human near" = all mask entries 0.
#pragma once

#include <vector>

#include "navsafe/common/model.h"
#include "navsafe/common/types.h"

namespace navsafe {

struct ObsLayout {
  static constexpr int kHumanContinuous = 8;  // features before the one-hot
  static constexpr int kRobotDim = 10;
  int num_beams = 360;
  int max_humans = 21;
  int class_capacity = 4;
  int human_dim = 12;  // kHumanContinuous + class_capacity
  int scan_offset = 0;
  int humans_offset = 0;
  int mask_offset = 0;
  int robot_offset = 0;
  int size = 0;
};

ObsLayout MakeObsLayout(const Model& m);

// Per-human quantities computed once per step and shared by the reward, the
// observation and the ground truth.
struct HumanDerived {
  double d_ah_m = 0.0;  // centre distance to the robot
  double d_c_m = 0.0;   // d_ah − r_a − r_h
  bool in_static = false;
  bool in_dynamic = false;
  double dz_radius_m = 0.0;
  double dz_opening_rad = 0.0;
  double dz_heading_rad = 0.0;
};

// The class a human of true class `class_index` is described as: through
// `class_view` when given (one entry per class), else the config's
// observation.class_permutation, else itself.
int32_t ToldClass(const Model& m, const int32_t* class_view, int32_t class_index);

// Writes the observation of `s` into `out` (layout.size floats). `scan` has
// num_beams ranges; `derived` has one entry per human of `s`. `max_steps`
// normalises time (the episode's limit; <= 0 = the config's). `class_view`
// (one entry per class, or null for the config's class_permutation) is the
// class each true class is described as (the class-shuffle ablation).
// `shown_goal`, when given, is the goal the goal features describe (a
// guidance subgoal, observation.goal_guidance); else s.goal.
void BuildObservation(const Model& m, const ObsLayout& layout, const WorldState& s,
                      const float* scan, const std::vector<HumanDerived>& derived, float* out,
                      int max_steps = 0, const int32_t* class_view = nullptr,
                      const Vec2* shown_goal = nullptr);

}  // namespace navsafe
