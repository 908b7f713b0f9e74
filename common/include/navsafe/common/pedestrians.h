// Social-force pedestrians (Helbing & Molnár 1995, as in libpedsim's
// ped_agent.cpp; SPEC §3). Integrated by our own code at dt: v += h·a,
// |v| ≤ v_max, p += h·v. Pure functions over plain data; no state of their
// own; thread-compatible.
#pragma once

#include <vector>

#include "navsafe/common/static_world.h"
#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"

namespace navsafe {

class Rng;

// Desired force (ê·v⁰ − v)/τ toward the current waypoint (unweighted).
Vec2 DesiredForce(const Human& h, double relaxation_time_s);

// Social force exerted on `self` by a neighbour at p_j with velocity v_j
// (unweighted; zero beyond neighbor_range_m or at zero distance).
Vec2 SocialForce(const Human& self, const Vec2& p_j, const Vec2& v_j,
                 const config::SocialForceConfig& sf);

// Obstacle force from the nearest static geometry only (unweighted):
// exp(−(dist − r_ped)/σ)·n̂; zero when there is no geometry.
Vec2 ObstacleForce(const Human& self, const StaticWorld& world,
                   const config::SocialForceConfig& sf);

// Samples a free point in the world's bounds keeping `margin_m` from static
// geometry. Returns false after a bounded number of tries.
bool SampleFreePoint(const StaticWorld& world, double margin_m, Rng* rng, Vec2* out);

// Advances all pedestrians by dt. When `robot` is non-null (switch
// robot_visible_to_pedestrians) the robot is a social-force neighbour with
// velocity `robot_vel`. Waypoint switching: the waypoint is reached within
// waypoint_radius_m, then loop/yoyo/random per Human::mode (random draws a
// fresh point ≥ min_sep from the previous one using `rng`).
void StepPedestrians(const config::PedestrianConfig& cfg, const StaticWorld& world,
                     const Vec2* robot_pos, const Vec2& robot_vel, double dt,
                     std::vector<Human>* humans, Rng* rng);

}  // namespace navsafe
