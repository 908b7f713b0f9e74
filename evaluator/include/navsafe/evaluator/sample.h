// Plain ground-truth samples the evaluator is fed: one WorldSample per step
// of an episode, framed by an EpisodeInfo (start) and an EpisodeEnd (the
// server's outcome). Both the DDS adapter and the in-process / record-replay
// path convert their data to these, so the metrics never see a protocol.
// Mirrors navsafe::WorldState + HumanDerived (common/include/navsafe/common/
// types.h, observation.h). Value types; thread-safe as values.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "navsafe/common/static_world.h"  // Segment, Circle (plain structs)
#include "navsafe/common/types.h"

namespace navsafe {
namespace eval {

// One human at one step, as the server's ground truth reports it.
struct HumanSample {
  int32_t class_index = 0;  // index into EpisodeInfo::class_names
  Vec2 pos;                 // [m] world frame
  Vec2 vel;                 // [m/s]
  double radius_m = 0.3;    // body radius r_h
  bool in_static = false;   // robot centre inside this human's static zone
  bool in_dynamic = false;  // ... inside its dynamic zone (the server's model)
};

// The world after `step` control steps of an episode (step 0 = the reset
// state, when the server publishes it; see EpisodeInfo::first_step).
struct WorldSample {
  int32_t step = 0;
  Vec2 robot_pos;  // [m]
  double robot_theta_rad = 0.0;
  double robot_v_mps = 0.0;    // last applied linear velocity
  double robot_w_radps = 0.0;  // last applied angular velocity
  std::vector<HumanSample> humans;
  // Optional extras; NaN / -1 / empty = not reported.
  double min_scan_m = std::numeric_limits<double>::quiet_NaN();
  int8_t server_contact = -1;                        // the server's geometric-contact flag (0/1)
  std::vector<float> scan;                           // ranges [m], for the live page only
  double scan_first_beam_rad = -1.5707963267948966;  // relative to the heading
};

// Dynamic-zone parameters (SPEC §4) for the evaluator's own zone check.
struct ZoneParams {
  double k_v = 1.5;    // d_dz = k_v · v_h + d_sz
  double a_v = 1.5;    // ϑ = (11π/6) · exp(−1.4 · a_v · v_h) + π/6
  bool sector = true;  // false: the authors' disc of radius d_dz
};

// What is known when an episode starts (the record's EpisodeHeader, the DDS
// episode-start event).
struct EpisodeInfo {
  uint64_t seed = 0;
  std::string scenario;                  // scenario name ("" for random episodes)
  Vec2 goal;                             // [m]
  double dt_s = 0.1;                     // control step
  double robot_radius_m = 0.3;           // r_a, for geometric contact
  std::vector<std::string> class_names;  // class index -> name
  // Step of the first sample: 0 when the reset state is published, 1 when the
  // first sample is the state after the first step.
  int32_t first_step = 0;
  // Optional: the static zone radius d_sz [m] per class index. When given
  // (one per class name), the evaluator recomputes zone membership from the
  // positions and velocities and counts disagreements with the samples'
  // in_static / in_dynamic flags.
  std::vector<double> class_static_zone_m;
  ZoneParams zones;
  // Optional static geometry checked for geometric contact besides the
  // humans (e.g. the arena walls); empty = humans only.
  std::vector<Segment> walls;
  std::vector<Circle> obstacles;
};

// The server's verdict at the end of an episode.
struct EpisodeEnd {
  Outcome outcome = Outcome::kRunning;
  int32_t steps = -1;  // steps taken; -1 = not reported
  double path_length_m = std::numeric_limits<double>::quiet_NaN();  // server's, optional
};

// Identity of one episode across servers and envs. `server` names the
// source (a server id, a record file); (server, env, episode) is unique.
struct EpisodeKey {
  std::string server;
  uint32_t env = 0;
  uint64_t episode = 0;
  bool operator==(const EpisodeKey& o) const {
    return env == o.env && episode == o.episode && server == o.server;
  }
  bool operator<(const EpisodeKey& o) const {
    if (server != o.server) return server < o.server;
    if (env != o.env) return env < o.env;
    return episode < o.episode;
  }
  std::string ToString() const;
};

struct EpisodeKeyHash {
  size_t operator()(const EpisodeKey& k) const {
    return std::hash<std::string>()(k.server) ^ (std::hash<uint64_t>()(k.episode) * 31u + k.env);
  }
};

// Outcome names used in every output ("success", "collision", ...).
const char* OutcomeLabel(Outcome o);
// Inverse of OutcomeLabel; false when `s` names no outcome.
bool ParseOutcomeLabel(const std::string& s, Outcome* out);

}  // namespace eval
}  // namespace navsafe
