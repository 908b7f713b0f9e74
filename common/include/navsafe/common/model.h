// Model: the immutable description of an env (MuJoCo's mjModel): the
// validated EnvConfig plus the derived tables the hot path reads. Shared
// read-only between envs; thread-safe.
#pragma once

#include <string>
#include <vector>

#include "navsafe/common/lidar.h"
#include "navsafe/common/status.h"
#include "navsafe/config.pb.h"

namespace navsafe {

struct PedClass {
  std::string name;
  int32_t id = 0;  // one-hot index (< class_capacity)
  double desired_speed_mps = 0.6;
  double radius_m = 0.3;
  double static_zone_m = 1.0;  // d_sz, also the dynamic zone's r_static
  double reward_zone_m = 1.0;  // the zone the rewards use (= static_zone_m unless set)
};

struct Model {
  config::EnvConfig cfg;
  std::vector<PedClass> classes;  // in config order; Human::class_index indexes this
  LidarParams lidar;

  // Index into `classes` by name, or -1.
  int ClassIndex(const std::string& name) const;
};

// Fills SPEC defaults where the config leaves them open (the class table when
// empty, the curriculum stages when empty), validates every field and builds
// the Model. `source` names the file in error messages.
Status BuildModel(const config::EnvConfig& cfg, const std::string& source, Model* out);

// Loads a text-format (.pbtxt/.txt) or JSON (.json) EnvConfig. Errors name the
// file, the field and the bad value. A comma-separated list
// ("profile.pbtxt,overlay.pbtxt") loads the first and overlays each later
// file on it: the fields it sets win, and a repeated field it sets replaces
// the earlier list.
Status LoadEnvConfig(const std::string& path, config::EnvConfig* out);
// The env config a checkpoint is evaluated in on the benchmark sets: its
// training config without the training world's random obstacles
// (world.num_static_obstacles and its _min), since SPEC §8's sets are the
// empty arena. Like standing_fraction and num_humans_min, which the
// benchmark generators ignore by themselves. Also back to their defaults
// (SPEC §8's draw): scenario.min_start_goal_m (7 m), wall_margin_m,
// spawn_clearance_factor and the pedestrians' speed jitter, which a training
// overlay may change. Obstacles, or any of these, for an evaluation come from
// an overlay laid on this (navsafe-bench-policy --env-overlay).
config::EnvConfig BenchmarkEnvOf(const config::EnvConfig& trained);

// The overlay rule of LoadEnvConfig's list, on a config in memory: every
// field `overlay` sets wins, and a repeated field it sets replaces dst's.
void OverlayEnvConfig(const config::EnvConfig& overlay, config::EnvConfig* dst);
// LoadEnvConfig + BuildModel.
Status LoadModel(const std::string& path, Model* out);

// The SPEC's default class table (adult 0, child 1, elder 2).
std::vector<config::PedestrianClass> DefaultClasses();

}  // namespace navsafe
