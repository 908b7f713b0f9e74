// Safety zones (SPEC §4): radius and opening formulas, sector membership,
// standing and very fast pedestrians, the disc option.
#include "navsafe/common/zones.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec2 Polar(const Vec2& c, double r, double a) {
  return {c.x + r * std::cos(a), c.y + r * std::sin(a)};
}

TEST(ZonesTest, RadiusFormulaAtSeveralSpeeds) {
  config::ZoneConfig z;  // k_v = 1.5
  // d_dz = 1.5·v + d_sz, by hand.
  EXPECT_NEAR(DynamicZoneRadius(0.0, 1.0, z), 1.0, 1e-12);
  EXPECT_NEAR(DynamicZoneRadius(0.1, 1.0, z), 1.15, 1e-12);
  EXPECT_NEAR(DynamicZoneRadius(0.6, 1.0, z), 1.9, 1e-12);
  EXPECT_NEAR(DynamicZoneRadius(0.4, 1.2, z), 1.8, 1e-12);
  EXPECT_NEAR(DynamicZoneRadius(0.1, 1.5, z), 1.65, 1e-12);
  z.set_k_v(2.0);
  EXPECT_NEAR(DynamicZoneRadius(0.5, 1.0, z), 2.0, 1e-12);
}

TEST(ZonesTest, OpeningFormulaAtSeveralSpeeds) {
  config::ZoneConfig z;  // a_v = 1.5
  // ϑ = (11π/6)·exp(−2.1·v) + π/6; values computed by hand (python).
  EXPECT_NEAR(DynamicZoneOpening(0.0, z), 2.0 * kPi, 1e-12);
  EXPECT_NEAR(DynamicZoneOpening(0.1, z), 5.192228881400162, 1e-12);
  EXPECT_NEAR(DynamicZoneOpening(0.4, z), 3.010072891882334, 1e-12);
  EXPECT_NEAR(DynamicZoneOpening(0.6, z), 2.157328686255178, 1e-12);
  EXPECT_NEAR(DynamicZoneOpening(1.0, z), 1.2288971704697238, 1e-12);
  // Monotone decreasing toward π/6.
  EXPECT_GT(DynamicZoneOpening(0.5, z), DynamicZoneOpening(0.6, z));
  EXPECT_NEAR(DynamicZoneOpening(50.0, z), kPi / 6.0, 1e-12);
}

TEST(ZonesTest, DynamicZoneGeometryFollowsHeading) {
  config::ZoneConfig z;
  const Vec2 vel(0.6 * std::cos(0.5), 0.6 * std::sin(0.5));
  const ZoneGeometry g = DynamicZone(vel, 1.0, z, config::ZONE_DYNAMIC);
  EXPECT_FALSE(g.full_disc);
  EXPECT_NEAR(g.radius_m, 1.9, 1e-12);
  EXPECT_NEAR(g.opening_rad, 2.157328686255178, 1e-12);
  EXPECT_NEAR(g.heading_rad, 0.5, 1e-12);
}

TEST(ZonesTest, SectorEdges) {
  config::ZoneConfig z;
  const Vec2 c(2.0, 3.0);
  const double heading = kPi / 6.0;
  const Vec2 vel(0.6 * std::cos(heading), 0.6 * std::sin(heading));
  const ZoneGeometry g = DynamicZone(vel, 1.0, z, config::ZONE_DYNAMIC);
  const double half = 0.5 * 2.157328686255178;
  for (double side : {1.0, -1.0}) {
    EXPECT_TRUE(InZone(g, c, Polar(c, 1.5, heading + side * (half - 0.01)))) << side;
    EXPECT_FALSE(InZone(g, c, Polar(c, 1.5, heading + side * (half + 0.01)))) << side;
  }
  // Straight ahead: strict radius 1.9.
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.89, heading)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 1.91, heading)));
  // Behind the pedestrian, even very close: outside.
  EXPECT_FALSE(InZone(g, c, Polar(c, 0.3, heading + kPi)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 0.3, heading + kPi / 2.0 + 0.2)));
  // The centre itself counts as inside.
  EXPECT_TRUE(InZone(g, c, c));
}

TEST(ZonesTest, SectorAcrossTheAngleWrap) {
  // Heading −x (π): points at angles just below −π and just above π around
  // the pedestrian are both straight ahead.
  config::ZoneConfig z;
  const Vec2 c(0.0, 0.0);
  const ZoneGeometry g = DynamicZone(Vec2(-1.0, 0.0), 1.0, z, config::ZONE_DYNAMIC);
  EXPECT_NEAR(std::fabs(g.heading_rad), kPi, 1e-12);
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.0, kPi - 0.1)));
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.0, -kPi + 0.1)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 1.0, 0.0)));
  // ϑ(1) / 2 = 0.6144; 0.6 inside, 0.63 outside on both sides of the wrap.
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.0, kPi + 0.6)));
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.0, kPi - 0.6)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 1.0, kPi + 0.63)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 1.0, kPi - 0.63)));
}

TEST(ZonesTest, StandingPedestrianIsDiscOfStaticRadius) {
  config::ZoneConfig z;
  const Vec2 c(5.0, 5.0);
  for (const Vec2& v : {Vec2(0.0, 0.0), Vec2(1e-12, -1e-12)}) {
    const ZoneGeometry g = DynamicZone(v, 1.5, z, config::ZONE_DYNAMIC);
    EXPECT_TRUE(g.full_disc);
    EXPECT_NEAR(g.radius_m, 1.5, 1e-12);
    for (double a = -kPi; a < kPi; a += kPi / 8.0) {
      EXPECT_TRUE(InZone(g, c, Polar(c, 1.49, a))) << a;
      EXPECT_FALSE(InZone(g, c, Polar(c, 1.51, a))) << a;
    }
  }
}

TEST(ZonesTest, VeryFastPedestrianNarrowLongSector) {
  config::ZoneConfig z;
  const Vec2 c(0.0, 0.0);
  const ZoneGeometry g = DynamicZone(Vec2(0.0, 10.0), 1.0, z, config::ZONE_DYNAMIC);
  EXPECT_NEAR(g.radius_m, 16.0, 1e-12);
  EXPECT_NEAR(g.opening_rad, kPi / 6.0, 1e-8);  // ±15°
  const double deg = kPi / 180.0;
  EXPECT_TRUE(InZone(g, c, Polar(c, 15.0, kPi / 2.0 + 14.0 * deg)));
  EXPECT_TRUE(InZone(g, c, Polar(c, 15.0, kPi / 2.0 - 14.0 * deg)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 15.0, kPi / 2.0 + 16.0 * deg)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 15.0, kPi / 2.0 - 16.0 * deg)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 16.5, kPi / 2.0)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 0.5, 0.0)));  // beside, within d_sz
}

TEST(ZonesTest, DiscOptionIsDiscOfDynamicRadius) {
  config::ZoneConfig z;
  const Vec2 c(1.0, 1.0);
  const ZoneGeometry g = DynamicZone(Vec2(0.6, 0.0), 1.0, z, config::ZONE_DYNAMIC_DISC);
  EXPECT_TRUE(g.full_disc);
  EXPECT_NEAR(g.radius_m, 1.9, 1e-12);
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.8, kPi)));  // behind, inside the disc
  EXPECT_TRUE(InZone(g, c, Polar(c, 1.8, kPi / 2.0)));
  EXPECT_FALSE(InZone(g, c, Polar(c, 1.95, kPi)));
}

TEST(ZonesTest, StaticZoneIsStrictDisc) {
  const ZoneGeometry g = StaticZone(1.2);
  EXPECT_TRUE(g.full_disc);
  EXPECT_NEAR(g.radius_m, 1.2, 1e-12);
  const Vec2 c(-3.0, 2.0);
  EXPECT_TRUE(InZone(g, c, Vec2(-3.0, 3.19)));
  EXPECT_FALSE(InZone(g, c, Vec2(-3.0, 3.2)));  // d_ah = d_sz is not inside
  EXPECT_FALSE(InZone(g, c, Vec2(-1.79, 2.0)));
  EXPECT_TRUE(InZone(g, c, c));
  // ZONE_STATIC through DynamicZone is the static disc, whatever the speed.
  const ZoneGeometry s =
      DynamicZone(Vec2(1.0, 0.0), 1.2, config::ZoneConfig(), config::ZONE_STATIC);
  EXPECT_TRUE(s.full_disc);
  EXPECT_NEAR(s.radius_m, 1.2, 1e-12);
}

TEST(ZonesTest, NonFiniteInputIsOutsideNotACrash) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  config::ZoneConfig z;
  const ZoneGeometry g = DynamicZone(Vec2(nan, 0.0), 1.0, z, config::ZONE_DYNAMIC);
  EXPECT_FALSE(InZone(g, Vec2(0.0, 0.0), Vec2(0.1, 0.0)));
  const ZoneGeometry s = StaticZone(1.0);
  EXPECT_FALSE(InZone(s, Vec2(nan, 0.0), Vec2(0.1, 0.0)));
  EXPECT_FALSE(InZone(s, Vec2(0.0, 0.0), Vec2(0.1, nan)));
}

}  // namespace
}  // namespace navsafe
