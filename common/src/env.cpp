#include "navsafe/common/env.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "navsafe/common/pedestrians.h"
#include "navsafe/common/rewards.h"
#include "navsafe/common/zones.h"

namespace navsafe {
namespace {

bool Finite(const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }

void HashBytes(uint64_t* h, const void* p, size_t n) {
  const unsigned char* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) {
    *h ^= b[i];
    *h *= 1099511628211ULL;
  }
}
void HashDouble(uint64_t* h, double v) { HashBytes(h, &v, sizeof(v)); }

// The smallest range of a scan: what `for (r : v) m = std::min(m, r)` from
// v[0] gives for ranges that are never NaN (the LiDAR clamps them), in 8
// independent lanes instead of one long dependency chain.
float MinRange(const std::vector<float>& v) {
  const size_t n = v.size();
  if (n < 8) {
    float m = n > 0 ? v[0] : 0.0f;
    for (float r : v) m = std::min(m, r);
    return m;
  }
  float lane[8];
  for (size_t k = 0; k < 8; ++k) lane[k] = v[k];
  size_t i = 8;
  for (; i + 8 <= n; i += 8) {
    for (size_t k = 0; k < 8; ++k) lane[k] = std::min(lane[k], v[i + k]);
  }
  for (; i < n; ++i) lane[0] = std::min(lane[0], v[i]);
  float m = lane[0];
  for (size_t k = 1; k < 8; ++k) m = std::min(m, lane[k]);
  return m;
}

}  // namespace

const char* OutcomeName(Outcome o) {
  switch (o) {
    case Outcome::kRunning:
      return "running";
    case Outcome::kSuccess:
      return "success";
    case Outcome::kCollision:
      return "collision";
    case Outcome::kTimeout:
      return "timeout";
    case Outcome::kError:
      return "error";
    case Outcome::kAborted:
      return "aborted";
  }
  return "unknown";
}

// A person's zones for a zone radius: SPEC's static_zone_m for the
// observation and the statistics (Sense), a class's reward_zone_m for the
// rewards (Step).
struct ZoneFlags {
  ZoneGeometry dz;
  bool in_static = false;
  bool in_dynamic = false;
};
ZoneFlags ZonesAt(const Model& m, const Human& h, const Vec2& robot, double d_ah_m, double zone_m) {
  ZoneFlags f;
  f.dz = DynamicZone(h.vel, zone_m, m.cfg.zones(), m.cfg.zones().dynamic_model());
  f.in_static = d_ah_m < zone_m;
  f.in_dynamic = InZone(f.dz, h.pos, robot);
  return f;
}

RobotState IntegrateUnicycle(const RobotState& s, const Action& a, double dt) {
  RobotState n = s;
  const double th = s.theta_rad;
  if (std::fabs(a.w_radps) < 1e-9) {
    n.pos.x += a.v_mps * dt * std::cos(th);
    n.pos.y += a.v_mps * dt * std::sin(th);
  } else {
    // Exact arc of radius v/w.
    const double th2 = th + a.w_radps * dt;
    const double r = a.v_mps / a.w_radps;
    n.pos.x += r * (std::sin(th2) - std::sin(th));
    n.pos.y += -r * (std::cos(th2) - std::cos(th));
  }
  n.theta_rad = std::remainder(th + a.w_radps * dt, 2.0 * 3.14159265358979323846);
  n.v_mps = a.v_mps;
  n.w_radps = a.w_radps;
  return n;
}

Action SanitizeAction(const config::RobotConfig& r, const Action& a, bool* clamped,
                      bool* rejected) {
  *clamped = false;
  *rejected = false;
  if (!std::isfinite(a.v_mps) || !std::isfinite(a.w_radps)) {
    *rejected = true;
    // A stop: zero velocity when the box allows it, else its nearest point.
    Action stop;
    stop.v_mps = std::clamp(0.0, r.v_min_mps(), r.v_max_mps());
    stop.w_radps = std::clamp(0.0, r.w_min_radps(), r.w_max_radps());
    return stop;
  }
  Action out;
  out.v_mps = std::clamp(a.v_mps, r.v_min_mps(), r.v_max_mps());
  out.w_radps = std::clamp(a.w_radps, r.w_min_radps(), r.w_max_radps());
  *clamped = out.v_mps != a.v_mps || out.w_radps != a.w_radps;
  return out;
}

Env::Env(std::shared_ptr<const Model> model)
    : model_(std::move(model)), layout_(MakeObsLayout(*model_)), lidar_(model_->lidar) {
  scan_.assign(layout_.num_beams, static_cast<float>(model_->lidar.range_max_m));
  obs_.assign(layout_.size, 0.0f);
}

double Env::goal_radius_m() const {
  const double e = model_->cfg.eval_goal_radius_m();
  return eval_mode_ && e > 0 ? e : model_->cfg.scenario().goal_radius_m();
}

int32_t Env::max_steps() const {
  return scenario_ && scenario_->max_steps > 0 ? scenario_->max_steps
                                               : model_->cfg.world().max_steps();
}

int32_t Env::told_class(int32_t class_index) const {
  return ToldClass(*model_, class_view_.empty() ? nullptr : class_view_.data(), class_index);
}

Status Env::Reset(std::shared_ptr<const Scenario> scenario, uint64_t seed, uint64_t episode_id) {
  if (!scenario || !scenario->world) return Status::InvalidArgument("Env::Reset: no scenario");
  for (const auto& h : scenario->humans) {
    if (h.class_index < 0 || h.class_index >= static_cast<int>(model_->classes.size())) {
      return Status::InvalidArgument("Env::Reset: human class index out of range");
    }
  }
  scenario_ = std::move(scenario);
  rng_.Seed(MixSeed(seed, 0xe0f1ULL));
  state_ = WorldState();
  state_.robot.pos = scenario_->robot_start;
  state_.robot.theta_rad = scenario_->robot_heading_rad;
  state_.goal = scenario_->goal;
  state_.episode_id = episode_id;
  state_.seed = seed;
  const double jitter = model_->cfg.pedestrians().social_force().speed_jitter_std_mps();
  state_.humans.reserve(scenario_->humans.size());
  for (const auto& hs : scenario_->humans) {
    const PedClass& cls = model_->classes[hs.class_index];
    Human h;
    h.class_index = hs.class_index;
    h.pos = hs.start;
    h.radius_m = cls.radius_m;
    h.desired_speed_mps = cls.desired_speed_mps;
    if (hs.desired_speed_mps >= 0.0) {
      h.desired_speed_mps = hs.desired_speed_mps;
    } else if (jitter > 0) {
      h.desired_speed_mps = std::max(0.0, rng_.Normal(cls.desired_speed_mps, jitter));
    }
    h.waypoints = hs.waypoints;
    h.mode = hs.mode;
    state_.humans.push_back(std::move(h));
  }
  class_view_.clear();
  if (model_->cfg.observation().class_permutation_per_episode()) {
    // Its own stream: the physics and the sensor noise stay as without it.
    Rng perm_rng(MixSeed(seed, 0xc1a55e5ULL));
    for (int32_t k = 0; k < static_cast<int32_t>(model_->classes.size()); ++k) {
      class_view_.push_back(k);
    }
    // observation.class_permutation_derangement: redraw until no class keeps
    // its own id (rejection keeps the derangements uniform; e draws expected).
    const bool derange = model_->cfg.observation().class_permutation_derangement();
    const auto keeps_one = [this] {
      for (size_t k = 0; k < class_view_.size(); ++k) {
        if (class_view_[k] == static_cast<int32_t>(k)) return true;
      }
      return false;
    };
    do {
      for (int32_t k = static_cast<int32_t>(class_view_.size()) - 1; k > 0; --k) {
        std::swap(class_view_[k], class_view_[perm_rng.UniformInt(static_cast<uint32_t>(k) + 1)]);
      }
    } while (derange && keeps_one());
  }
  if (model_->cfg.observation().goal_guidance()) {
    const auto& o = model_->cfg.observation();
    GuideOptions go;
    go.cell_m = o.guidance_cell_m();
    go.path_clearance_m = o.guidance_path_clearance_m();
    go.sight_clearance_m = o.guidance_sight_clearance_m();
    go.goal_clearance_m = o.guidance_goal_clearance_m();
    go.lookahead_m = o.guidance_lookahead_m();
    guide_.Reset(scenario_->world, state_.goal, go);
  }
  state_.prev_goal_dist_m = (state_.goal - state_.robot.pos).Norm();
  derived_.resize(state_.humans.size());
  human_circles_.resize(state_.humans.size());
  has_episode_ = true;
  ++counters_.episodes;
  Sense();
  return Status::Ok();
}

void Env::Sense() {
  const Model& m = *model_;
  const double ra = m.cfg.robot().radius_m();
  for (size_t i = 0; i < state_.humans.size(); ++i) {
    const Human& h = state_.humans[i];
    human_circles_[i] = Circle{h.pos, h.radius_m};
    const PedClass& cls = m.classes[h.class_index];
    HumanDerived& d = derived_[i];
    d.d_ah_m = (h.pos - state_.robot.pos).Norm();
    d.d_c_m = d.d_ah_m - ra - h.radius_m;
    const ZoneFlags z = ZonesAt(m, h, state_.robot.pos, d.d_ah_m, cls.static_zone_m);
    d.in_static = z.in_static;
    d.in_dynamic = z.in_dynamic;
    d.dz_radius_m = z.dz.radius_m;
    d.dz_opening_rad = z.dz.opening_rad;
    d.dz_heading_rad = z.dz.heading_rad;
  }
  const bool noisy = m.lidar.noise_std_m > 0 || m.lidar.dropout_prob > 0;
  lidar_.Scan(state_.robot.pos, state_.robot.theta_rad, *scenario_->world, human_circles_,
              scan_.data(), noisy ? &rng_ : nullptr);
  // The goal the policy is shown: a subgoal when a wall hides the goal.
  const Vec2 shown =
      m.cfg.observation().goal_guidance() ? guide_.Target(state_.robot.pos) : state_.goal;
  BuildObservation(m, layout_, state_, scan_.data(), derived_, obs_.data(), max_steps(),
                   class_view_.empty() ? nullptr : class_view_.data(), &shown);
}

double Env::ClearanceAt(const Vec2& p) const {
  double d = scenario_->world->NearestObstacle(p, nullptr);
  for (const Human& h : state_.humans) d = std::min(d, (h.pos - p).Norm() - h.radius_m);
  return d;
}

bool Env::SafetyStop(Action* a) const {
  const Model& m = *model_;
  const double dt = m.cfg.world().dt_s();
  const double need = m.cfg.robot().collision_distance_m() + m.cfg.robot().safety_stop_margin_m();
  const double now = ClearanceAt(state_.robot.pos);
  // Safe: the pose after the step (and half-way) keeps the clearance, or
  // gets no closer than now.
  auto safe = [&](double v) {
    Action t = *a;
    t.v_mps = v;
    for (const double f : {0.5, 1.0}) {
      const double c = ClearanceAt(IntegrateUnicycle(state_.robot, t, dt * f).pos);
      if (c < need && c < now) return false;
    }
    return true;
  };
  if (a->v_mps <= 0.0 || safe(a->v_mps)) return false;
  double lo = 0.0, hi = a->v_mps;  // safe(lo) holds: a stop keeps the pose
  for (int i = 0; i < 8; ++i) {
    const double mid = 0.5 * (lo + hi);
    (safe(mid) ? lo : hi) = mid;
  }
  a->v_mps = lo;
  return true;
}

StepInfo Env::Step(const Action& action) {
  StepInfo info;
  if (!has_episode_ || state_.outcome != Outcome::kRunning) {
    info.outcome = Outcome::kAborted;
    info.done = true;
    return info;
  }
  const Model& m = *model_;
  const double dt = m.cfg.world().dt_s();
  ++counters_.steps;

  // Command: clamp to the action box, reject non-finite (a stop).
  info.applied = SanitizeAction(m.cfg.robot(), action, &info.action_clamped, &info.action_rejected);
  if (info.action_clamped) ++counters_.actions_clamped;
  if (info.action_rejected) ++counters_.actions_nonfinite;
  if (m.cfg.robot().safety_stop() && SafetyStop(&info.applied)) ++counters_.safety_stops;

  // Robot kinematics, then pedestrians from the state at the start of the step
  // (the robot's pre-step pose when it is visible to them).
  const Vec2 robot_prev = state_.robot.pos;
  const Vec2 robot_vel(state_.robot.v_mps * std::cos(state_.robot.theta_rad),
                       state_.robot.v_mps * std::sin(state_.robot.theta_rad));
  state_.robot = IntegrateUnicycle(state_.robot, info.applied, dt);
  const bool visible = m.cfg.pedestrians().social_force().robot_visible_to_pedestrians();
  StepPedestrians(m.cfg.pedestrians(), *scenario_->world, visible ? &robot_prev : nullptr,
                  robot_vel, dt, &state_.humans, &rng_);
  ++state_.step;
  state_.path_length_m += (state_.robot.pos - robot_prev).Norm();

  // Numerical blow-up: end the episode as an error, never propagate it.
  bool finite = Finite(state_.robot.pos) && std::isfinite(state_.robot.theta_rad);
  for (const auto& h : state_.humans) finite = finite && Finite(h.pos) && Finite(h.vel);
  if (!finite) {
    ++counters_.nonfinite_state;
    state_.outcome = Outcome::kError;
    info.outcome = Outcome::kError;
    info.done = true;
    return info;  // the previous observation stays; the state is not sensed
  }

  Sense();

  // Outcome: laser collision first (safety), then goal, then timeout.
  const float min_scan = MinRange(scan_);
  info.min_scan_m = min_scan;
  const double d_r = m.cfg.robot().collision_distance_m();
  info.laser_collision = min_scan < d_r;
  const double ra = m.cfg.robot().radius_m();
  bool contact = scenario_->world->DiscOverlaps(state_.robot.pos, ra);
  for (const auto& d : derived_) contact = contact || d.d_c_m < 0.0;
  info.geometric_contact = contact;
  if (info.geometric_contact != info.laser_collision) ++counters_.collision_disagreements;

  const double goal_dist = (state_.goal - state_.robot.pos).Norm();
  const bool arrived = !info.laser_collision && goal_dist < goal_radius_m();
  if (info.laser_collision) {
    info.outcome = Outcome::kCollision;
  } else if (arrived) {
    info.outcome = Outcome::kSuccess;
  } else if (state_.step >= max_steps()) {
    info.outcome = Outcome::kTimeout;
    info.truncated = true;
  }
  info.done = info.outcome != Outcome::kRunning;
  state_.outcome = info.outcome;

  // Rewards, every term separately.
  RewardInput rin;
  rin.prev_goal_dist_m = state_.prev_goal_dist_m;
  rin.goal_dist_m = goal_dist;
  rin.t_norm = std::min(1.0, static_cast<double>(state_.step) / max_steps());
  rin.arrived = arrived;
  rin.collided = info.laser_collision;
  rin.min_scan_m = min_scan;
  rin.collision_distance_m = d_r;
  thread_local std::vector<HumanZoneInput> zin;
  zin.resize(state_.humans.size());
  for (size_t i = 0; i < state_.humans.size(); ++i) {
    const Human& h = state_.humans[i];
    const HumanDerived& d = derived_[i];
    const PedClass& cls = m.classes[h.class_index];
    HumanZoneInput& z = zin[i];
    z.d_ah_m = d.d_ah_m;
    z.d_sz_m = cls.static_zone_m;
    z.in_static = d.in_static;
    z.in_dynamic = d.in_dynamic;
    z.d_c_m = d.d_c_m;
    z.d_dz_m = d.dz_radius_m;
    z.human_radius_m = h.radius_m;
    if (cls.reward_zone_m != cls.static_zone_m) {  // a training margin for this class
      const ZoneFlags rz = ZonesAt(m, h, state_.robot.pos, d.d_ah_m, cls.reward_zone_m);
      z.d_sz_m = cls.reward_zone_m;
      z.in_static = rz.in_static;
      z.in_dynamic = rz.in_dynamic;
      z.d_dz_m = rz.dz.radius_m;
    }
  }
  info.reward = ComputeReward(m.cfg.reward(), rin, zin);
  state_.prev_goal_dist_m = goal_dist;
  return info;
}

uint64_t Env::StateHash() const {
  uint64_t h = 14695981039346656037ULL;
  HashDouble(&h, state_.robot.pos.x);
  HashDouble(&h, state_.robot.pos.y);
  HashDouble(&h, state_.robot.theta_rad);
  HashDouble(&h, state_.robot.v_mps);
  HashDouble(&h, state_.robot.w_radps);
  HashDouble(&h, state_.goal.x);
  HashDouble(&h, state_.goal.y);
  HashBytes(&h, &state_.step, sizeof(state_.step));
  for (const auto& hu : state_.humans) {
    HashDouble(&h, hu.pos.x);
    HashDouble(&h, hu.pos.y);
    HashDouble(&h, hu.vel.x);
    HashDouble(&h, hu.vel.y);
    HashBytes(&h, &hu.waypoint_index, sizeof(hu.waypoint_index));
  }
  HashBytes(&h, scan_.data(), scan_.size() * sizeof(float));
  return h;
}

Action StraightToGoalAction(const Env& env) {
  const WorldState& s = env.state();
  const auto& r = env.model().cfg.robot();
  const Vec2 g = s.goal - s.robot.pos;
  const double phi = std::remainder(std::atan2(g.y, g.x) - s.robot.theta_rad, 2 * M_PI);
  Action a;
  a.w_radps = 2.0 * phi;
  a.v_mps = r.v_max_mps() * std::max(0.0, std::cos(phi));
  return a;
}

}  // namespace navsafe
