// Safety zones (SPEC §4): the static disc and Samsani's dynamic sector.
// Pure functions; thread-safe.
#pragma once

#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"

namespace navsafe {

// Geometry of a zone around one pedestrian.
struct ZoneGeometry {
  double radius_m = 0.0;     // d_sz or d_dz
  double opening_rad = 0.0;  // ϑ (2π for a disc)
  double heading_rad = 0.0;  // sector axis: the pedestrian's heading
  bool full_disc = true;     // true when ϑ ≥ 2π or the pedestrian stands
};

// d_dz = k_v · v_h + r_static.
double DynamicZoneRadius(double speed_mps, double r_static_m, const config::ZoneConfig& z);
// ϑ = (11π/6) · exp(−1.4 · a_v · v_h) + π/6.
double DynamicZoneOpening(double speed_mps, const config::ZoneConfig& z);

ZoneGeometry StaticZone(double d_sz_m);
// model: ZONE_DYNAMIC (sector) or ZONE_DYNAMIC_DISC (the authors' always-true
// test: a disc of radius d_dz). A standing pedestrian (|v| < 1e-9) has no
// heading: its zone is the full disc of radius d_sz (ϑ = 2π there anyway).
ZoneGeometry DynamicZone(const Vec2& vel, double r_static_m, const config::ZoneConfig& z,
                         config::ZoneModel model);

// True when `point` lies inside the zone centred at `center` (strict radius).
bool InZone(const ZoneGeometry& zone, const Vec2& center, const Vec2& point);

}  // namespace navsafe
