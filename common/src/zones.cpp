// Safety zones (SPEC §4). The dynamic zone is Samsani's sector; the authors'
// code tested `a ≥ −ϑ/2 or a ≤ ϑ/2` (always true), which ZONE_DYNAMIC_DISC
// reproduces as a disc of radius d_dz.
#include "navsafe/common/zones.h"

#include <cmath>

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// Below this speed [m/s] a pedestrian stands: no heading, disc of d_sz.
constexpr double kStandingSpeedMps = 1e-9;

ZoneGeometry Disc(double radius_m, double heading_rad) {
  ZoneGeometry z;
  z.radius_m = radius_m;
  z.opening_rad = kTwoPi;
  z.heading_rad = heading_rad;
  z.full_disc = true;
  return z;
}

// Wraps an angle to (−π, π].
double WrapAngle(double a) {
  a = std::remainder(a, kTwoPi);  // [−π, π]
  if (a <= -kPi) a += kTwoPi;
  return a;
}

}  // namespace

double DynamicZoneRadius(double speed_mps, double r_static_m, const config::ZoneConfig& z) {
  return z.k_v() * speed_mps + r_static_m;
}

double DynamicZoneOpening(double speed_mps, const config::ZoneConfig& z) {
  return (11.0 * kPi / 6.0) * std::exp(-1.4 * z.a_v() * speed_mps) + kPi / 6.0;
}

ZoneGeometry StaticZone(double d_sz_m) { return Disc(d_sz_m, 0.0); }

ZoneGeometry DynamicZone(const Vec2& vel, double r_static_m, const config::ZoneConfig& z,
                         config::ZoneModel model) {
  if (model == config::ZONE_STATIC) return StaticZone(r_static_m);
  const double speed = vel.Norm();
  // Standing: no heading; ϑ(0) = 2π and d_dz(0) = d_sz, so the disc of d_sz.
  if (speed < kStandingSpeedMps) return Disc(r_static_m, 0.0);
  const double heading = std::atan2(vel.y, vel.x);
  const double radius = DynamicZoneRadius(speed, r_static_m, z);
  if (model == config::ZONE_DYNAMIC_DISC) return Disc(radius, heading);
  ZoneGeometry g;
  g.radius_m = radius;
  g.opening_rad = DynamicZoneOpening(speed, z);
  g.heading_rad = heading;
  g.full_disc = g.opening_rad >= kTwoPi;
  return g;
}

bool InZone(const ZoneGeometry& zone, const Vec2& center, const Vec2& point) {
  const Vec2 d = point - center;
  // Strict radius, on the same Norm() as d_ah elsewhere; NaN anywhere
  // compares false (outside).
  const double dist = d.Norm();
  if (!(dist < zone.radius_m)) return false;
  if (zone.full_disc || dist == 0.0) return true;  // the centre counts as inside
  const double rel = WrapAngle(std::atan2(d.y, d.x) - zone.heading_rad);
  return std::fabs(rel) <= 0.5 * zone.opening_rad;
}

}  // namespace navsafe
