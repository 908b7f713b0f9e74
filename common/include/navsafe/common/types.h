// Plain data types of the simulation core: the mutable world state of one
// env, actions, per-step results. No behaviour, no DDS. Units in names.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace navsafe {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
  Vec2() = default;
  Vec2(double x_, double y_) : x(x_), y(y_) {}
  Vec2 operator+(const Vec2& o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(const Vec2& o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double s) const { return {x * s, y * s}; }
  Vec2& operator+=(const Vec2& o) {
    x += o.x;
    y += o.y;
    return *this;
  }
  double Dot(const Vec2& o) const { return x * o.x + y * o.y; }
  double Cross(const Vec2& o) const { return x * o.y - y * o.x; }
  double Norm() const { return std::sqrt(x * x + y * y); }
  double SquaredNorm() const { return x * x + y * y; }
};

enum class Outcome : int32_t {
  kRunning = 0,
  kSuccess = 1,    // reached the goal
  kCollision = 2,  // laser rule min(O_L) < d_r
  kTimeout = 3,    // max_steps reached (truncation)
  kError = 4,      // non-finite state: episode aborted, counted
  kAborted = 5,    // stopped from outside (server shutdown, client lost)
};
const char* OutcomeName(Outcome o);

enum class WaypointMode : int32_t { kLoop = 0, kYoyo = 1, kRandom = 2 };

// Velocity command of the unicycle robot.
struct Action {
  double v_mps = 0.0;    // linear
  double w_radps = 0.0;  // angular
};

struct RobotState {
  Vec2 pos;                // [m] world frame
  double theta_rad = 0.0;  // heading
  double v_mps = 0.0;      // last applied linear velocity
  double w_radps = 0.0;    // last applied angular velocity
};

struct Human {
  int32_t class_index = 0;  // index into Model::classes
  Vec2 pos;                 // [m]
  Vec2 vel;                 // [m/s]
  double radius_m = 0.3;
  double desired_speed_mps = 0.6;
  std::vector<Vec2> waypoints;
  int32_t waypoint_index = 0;
  int32_t waypoint_dir = 1;  // +1 / -1 for yoyo
  WaypointMode mode = WaypointMode::kLoop;
};

// Per-step reward, each term separately (SPEC §5) and the sum.
struct RewardTerms {
  double arrival = 0.0;        // r_s
  double collision = 0.0;      // r_c
  double progress = 0.0;       // r_p
  double static_zone = 0.0;    // r_sz (summed over humans; 0 unless variant sz)
  double dynamic_zone = 0.0;   // r_dz (summed over humans; 0 unless variant dz)
  double near_obstacle = 0.0;  // table1's near-obstacle penalty
  double total = 0.0;          // the variant's sum

  // Term-wise sum (rollout statistics).
  RewardTerms& operator+=(const RewardTerms& o) {
    arrival += o.arrival;
    collision += o.collision;
    progress += o.progress;
    static_zone += o.static_zone;
    dynamic_zone += o.dynamic_zone;
    near_obstacle += o.near_obstacle;
    total += o.total;
    return *this;
  }
};

// Counters of rejected or corrected input and numerical trouble. Never reset
// by an episode reset: they accumulate over the env's life.
struct EnvCounters {
  uint64_t steps = 0;
  uint64_t episodes = 0;
  uint64_t actions_clamped = 0;          // out-of-range command clamped
  uint64_t actions_nonfinite = 0;        // NaN/inf command replaced by a stop
  uint64_t nonfinite_state = 0;          // episodes ended with Outcome::kError
  uint64_t collision_disagreements = 0;  // laser vs geometric collision differ
  uint64_t safety_stops = 0;             // commands slowed by robot.safety_stop
};

// The mutable state of one env (MuJoCo's mjData). The immutable part is
// Model + Scenario.
struct WorldState {
  RobotState robot;
  Vec2 goal;
  std::vector<Human> humans;
  int32_t step = 0;  // steps taken in this episode
  uint64_t episode_id = 0;
  uint64_t seed = 0;  // seed of this episode
  Outcome outcome = Outcome::kRunning;
  double prev_goal_dist_m = 0.0;
  double path_length_m = 0.0;
};

}  // namespace navsafe
