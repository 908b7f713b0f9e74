// Social-force pedestrians (SPEC §3), following libpedsim's ped_agent.cpp:
// desired, social and obstacle forces, weighted and summed, integrated at the
// sim step with a speed clamp.
//
// Choices made here (SPEC leaves them to us):
// - v_max = desired_speed × max_speed_factor (libpedsim's 1.3).
// - All forces of a step are computed from the state at the start of the step
//   (a simultaneous update); the result does not depend on the humans' order.
// - The social force is antisymmetric: for the pair (i, j), D_ji = −D_ij, so
//   t_ji = −t_ij, θ_ji = θ_ij, B_ji = B_ij and F_ji = −F_ij exactly. Each pair
//   is therefore evaluated once and applied to both (half the exp/atan2 work).
// - sign(θ) is libpedsim's Tangle::sign(): 0 at θ = 0, so two pedestrians on
//   an exactly collinear head-on course feel no sideways push (as in
//   libpedsim); any lateral offset breaks the tie.
// - An empty waypoint list draws a random waypoint (any mode); kRandom
//   replaces each reached waypoint by a fresh random one. Random waypoints
//   keep a wall margin at which the pedestrian's desired force still beats
//   the obstacle force (ReachableMargin), so that they can be reached.
// - A waypoint closer to static geometry than the pedestrian's force balance
//   distance s* (where the obstacle force equals the desired force, SPEC's
//   weights: 2.0 m for an adult, 3.4 m for an elder) can never be reached
//   within waypoint_radius_m: the pedestrian would stand still in front of
//   it forever. Such a waypoint counts as reached within
//   waypoint_radius_m + √2·(s* + 0.25 m − clearance) (√2 covers a corner), so
//   crowds keep walking whatever waypoints a scenario or generator chose.
// - Non-finite state is not repaired here: NaN propagates and the env detects
//   it after the step (Outcome::kError). Nothing here loops on NaN.
#include "navsafe/common/pedestrians.h"

#include <cmath>
#include <limits>
#include <vector>

#include "navsafe/common/rng.h"

namespace navsafe {
namespace {

// Tries of SampleFreePoint before giving up.
constexpr int kFreePointTries = 200;
// Draws of a free point per random waypoint while looking for one at least
// random_waypoint_min_sep_m from the previous waypoint.
constexpr int kWaypointTries = 32;
// Slack added to the reachable wall margin of random waypoints [m].
constexpr double kMarginSlackM = 0.5;
// Slack on the balance distance for waypoints blocked by a wall [m]: the
// pedestrian approaches s* only asymptotically.
constexpr double kBlockedSlackM = 0.25;
constexpr double kSqrt2 = 1.4142135623730951;

inline bool IsFinite(const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// libpedsim's Tangle::sign(): −1, 0 or +1.
inline double Sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

// Social force on i from j, given d = p_j − p_i and dv = v_i − v_j. Zero at
// zero distance, beyond `range2_m2` (squared range) and when |D| = 0.
inline Vec2 PairForce(const Vec2& d, const Vec2& dv, double range2_m2,
                      const config::SocialForceConfig& sf) {
  const double dist2 = d.SquaredNorm();
  if (!(dist2 > 0.0) || dist2 > range2_m2) return {};
  const double dist = std::sqrt(dist2);
  const Vec2 dhat = d * (1.0 / dist);
  const Vec2 D = dv * sf.lambda_importance() + dhat;
  const double dlen = D.Norm();
  // |D| = 0 (no interaction direction) or a non-finite velocity: no force,
  // so that one broken neighbour does not poison the others.
  if (!(dlen > 0.0 && dlen < std::numeric_limits<double>::infinity())) return {};
  const Vec2 t = D * (1.0 / dlen);
  // Signed angle from t to d̂, in (−π, π].
  const double theta = std::atan2(t.Cross(dhat), t.Dot(dhat));
  const double B = sf.gamma() * dlen;
  const double base = -dist / B;
  const double nvt = sf.n_prime() * B * theta;
  const double nat = sf.n() * B * theta;
  const double vel_amount = -std::exp(base - nvt * nvt);
  const double ang_amount = -Sign(theta) * std::exp(base - nat * nat);
  // t⊥ = t rotated by +90° (libpedsim's leftNormalVector).
  const Vec2 t_perp(-t.y, t.x);
  return t * vel_amount + t_perp * ang_amount;
}

// Force balance distance s* [m] from static geometry: a standing pedestrian
// pushed straight at a wall stops where w_o·exp(−(s − r)/σ) = w_d·v⁰/τ.
// r when the desired force always wins (or the pedestrian has no speed).
double BalanceDistance(const Human& h, const config::SocialForceConfig& sf) {
  const double desired = sf.weight_desired() * h.desired_speed_mps / sf.relaxation_time_s();
  double s = h.radius_m;
  if (desired > 0.0 && sf.weight_obstacle() > desired) {
    s += sf.obstacle_sigma_m() * std::log(sf.weight_obstacle() / desired);
  }
  return std::isfinite(s) ? s : h.radius_m;
}

// Wall margin of random waypoints: beyond the balance distance, so that they
// are reached within waypoint_radius_m.
double ReachableMargin(const Human& h, const config::PedestrianConfig& cfg) {
  const auto& sf = cfg.social_force();
  const double margin = BalanceDistance(h, sf) + sf.waypoint_radius_m() + kMarginSlackM;
  return margin > 0.0 ? margin : h.radius_m;
}

// True when `wp` counts as reached from the pedestrian's position: within
// waypoint_radius_m, or, for a waypoint too close to static geometry to be
// reached, within the enlarged radius described at the top of this file.
bool WaypointReached(const Human& h, const Vec2& wp, const config::SocialForceConfig& sf,
                     const StaticWorld& world) {
  const double r = sf.waypoint_radius_m();
  const double dist2 = (wp - h.pos).SquaredNorm();
  if (dist2 < r * r) return true;
  const double s_star = BalanceDistance(h, sf) + kBlockedSlackM;
  const double reach_max = r + kSqrt2 * s_star;  // clearance ≥ 0
  if (!(dist2 < reach_max * reach_max)) return false;
  Vec2 away;
  const double clearance = world.NearestObstacle(wp, &away);  // +inf: none
  if (!(clearance < s_star)) return false;
  const double reach = r + kSqrt2 * (s_star - clearance);
  return dist2 < reach * reach;
}

// A random waypoint ≥ random_waypoint_min_sep_m from `prev` (the farthest of
// the tries when none is that far). False when no free point was found.
bool SampleRandomWaypoint(const config::PedestrianConfig& cfg, const StaticWorld& world,
                          const Human& h, const Vec2& prev, Rng* rng, Vec2* out) {
  if (rng == nullptr) return false;
  const double margin = ReachableMargin(h, cfg);
  const double min_sep2 = cfg.random_waypoint_min_sep_m() * cfg.random_waypoint_min_sep_m();
  bool found = false;
  double best2 = -1.0;
  for (int k = 0; k < kWaypointTries; ++k) {
    Vec2 p;
    if (!SampleFreePoint(world, margin, rng, &p)) break;
    const double sep2 = (p - prev).SquaredNorm();
    if (sep2 > best2 || !found) {
      best2 = sep2;
      *out = p;
      found = true;
    }
    if (sep2 >= min_sep2) break;
  }
  return found;
}

// Makes the waypoint index and direction valid and switches to the next
// waypoint when the current one is reached (WaypointReached).
void UpdateWaypoint(const config::PedestrianConfig& cfg, const StaticWorld& world, Human* h,
                    Rng* rng) {
  if (h->waypoints.empty()) {
    // List exhausted: draw a first random waypoint (one allocation per
    // human and episode at most).
    Vec2 wp;
    if (IsFinite(h->pos) && SampleRandomWaypoint(cfg, world, *h, h->pos, rng, &wp)) {
      h->waypoints.push_back(wp);
      h->waypoint_index = 0;
    }
    return;
  }
  const int32_t n = static_cast<int32_t>(h->waypoints.size());
  if (h->waypoint_index < 0 || h->waypoint_index >= n) h->waypoint_index = 0;
  if (h->waypoint_dir != 1 && h->waypoint_dir != -1) h->waypoint_dir = 1;

  const Vec2 cur = h->waypoints[h->waypoint_index];
  if (!WaypointReached(*h, cur, cfg.social_force(), world)) return;

  switch (h->mode) {
    case WaypointMode::kLoop:
      h->waypoint_index = (h->waypoint_index + 1) % n;
      break;
    case WaypointMode::kYoyo: {
      if (n == 1) break;
      int32_t next = h->waypoint_index + h->waypoint_dir;
      if (next < 0 || next >= n) {
        h->waypoint_dir = -h->waypoint_dir;
        next = h->waypoint_index + h->waypoint_dir;
      }
      h->waypoint_index = next;
      break;
    }
    case WaypointMode::kRandom: {
      Vec2 wp;
      if (SampleRandomWaypoint(cfg, world, *h, cur, rng, &wp)) {
        h->waypoints[h->waypoint_index] = wp;
      }
      break;
    }
  }
}

// Per-thread scratch for the accelerations of one step: grows to the largest
// crowd seen, then StepPedestrians allocates nothing.
std::vector<Vec2>& AccelScratch() {
  thread_local std::vector<Vec2> scratch;
  return scratch;
}

}  // namespace

Vec2 DesiredForce(const Human& h, double relaxation_time_s) {
  const double inv_tau = 1.0 / relaxation_time_s;
  const int32_t n = static_cast<int32_t>(h.waypoints.size());
  // No destination: libpedsim's "don't move" force −v/τ.
  if (h.waypoint_index < 0 || h.waypoint_index >= n) return h.vel * -inv_tau;
  const Vec2 diff = h.waypoints[h.waypoint_index] - h.pos;
  const double dist = diff.Norm();
  Vec2 e;  // ê = 0 at the waypoint
  if (dist > 0.0) e = diff * (1.0 / dist);
  return (e * h.desired_speed_mps - h.vel) * inv_tau;
}

Vec2 SocialForce(const Human& self, const Vec2& p_j, const Vec2& v_j,
                 const config::SocialForceConfig& sf) {
  const double range = sf.neighbor_range_m();
  return PairForce(p_j - self.pos, self.vel - v_j, range * range, sf);
}

Vec2 ObstacleForce(const Human& self, const StaticWorld& world,
                   const config::SocialForceConfig& sf) {
  if (!IsFinite(self.pos)) return {};
  Vec2 away;
  const double dist = world.NearestObstacle(self.pos, &away);
  if (!std::isfinite(dist)) return {};  // no geometry
  return away * std::exp(-(dist - self.radius_m) / sf.obstacle_sigma_m());
}

bool SampleFreePoint(const StaticWorld& world, double margin_m, Rng* rng, Vec2* out) {
  if (rng == nullptr || out == nullptr) return false;
  const Vec2 lo = world.min_corner() + Vec2(margin_m, margin_m);
  const Vec2 hi = world.max_corner() - Vec2(margin_m, margin_m);
  if (!(hi.x > lo.x && hi.y > lo.y) || !IsFinite(lo) || !IsFinite(hi)) return false;
  for (int k = 0; k < kFreePointTries; ++k) {
    const Vec2 p(rng->Uniform(lo.x, hi.x), rng->Uniform(lo.y, hi.y));
    Vec2 away;
    if (world.NearestObstacle(p, &away) < margin_m) continue;
    if (world.PointInsideSolid(p)) continue;
    *out = p;
    return true;
  }
  return false;
}

void StepPedestrians(const config::PedestrianConfig& cfg, const StaticWorld& world,
                     const Vec2* robot_pos, const Vec2& robot_vel, double dt,
                     std::vector<Human>* humans, Rng* rng) {
  if (humans == nullptr || humans->empty()) return;
  const auto& sf = cfg.social_force();
  const size_t n = humans->size();
  std::vector<Vec2>& acc = AccelScratch();
  acc.assign(n, Vec2());
  Human* hs = humans->data();
  const double range = sf.neighbor_range_m();
  const double range2 = range * range;
  const double w_s = sf.weight_social();

  // Waypoints, desired, obstacle and robot forces, from the start-of-step state
  // (switching a waypoint changes only that human's own target).
  for (size_t i = 0; i < n; ++i) {
    Human& h = hs[i];
    UpdateWaypoint(cfg, world, &h, rng);
    Vec2 a = DesiredForce(h, sf.relaxation_time_s()) * sf.weight_desired();
    if (sf.weight_obstacle() != 0.0) a += ObstacleForce(h, world, sf) * sf.weight_obstacle();
    if (robot_pos != nullptr && w_s != 0.0) {
      a += PairForce(*robot_pos - h.pos, h.vel - robot_vel, range2, sf) * w_s;
    }
    acc[i] = a;
  }
  // Social forces between humans, each pair once (F_ji = −F_ij).
  if (w_s != 0.0) {
    for (size_t i = 0; i + 1 < n; ++i) {
      for (size_t j = i + 1; j < n; ++j) {
        const Vec2 f = PairForce(hs[j].pos - hs[i].pos, hs[i].vel - hs[j].vel, range2, sf) * w_s;
        acc[i] += f;
        acc[j] = acc[j] - f;
      }
    }
  }
  // Integrate: v += dt·a, |v| ≤ v⁰·max_speed_factor, p += dt·v.
  for (size_t i = 0; i < n; ++i) {
    Human& h = hs[i];
    h.vel += acc[i] * dt;
    const double v_max = h.desired_speed_mps * sf.max_speed_factor();
    const double speed2 = h.vel.SquaredNorm();
    if (speed2 > v_max * v_max) {
      const double speed = std::sqrt(speed2);
      h.vel = speed > 0.0 && v_max > 0.0 ? h.vel * (v_max / speed) : Vec2();
    }
    h.pos += h.vel * dt;
  }
}

}  // namespace navsafe
