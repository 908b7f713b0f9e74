// StaticWorld: distances, overlaps, inside tests and the Box2D mirror,
// against hand-computed values.
#include "navsafe/common/static_world.h"

#include <box2d/box2d.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(StaticWorldTest, EmptyWorldIsInfinitelyFar) {
  StaticWorld w;
  w.Build();
  Vec2 dir(5.0, 5.0);
  EXPECT_TRUE(std::isinf(w.NearestObstacle({1.0, 2.0}, &dir)));
  EXPECT_FALSE(w.DiscOverlaps({1.0, 2.0}, 100.0));
  EXPECT_FALSE(w.PointInsideSolid({1.0, 2.0}));
}

TEST(StaticWorldTest, PointNearArenaWall) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.Build();
  Vec2 dir;
  // Closest is the left wall x = 0 (1 m), then the bottom wall (3 m).
  EXPECT_DOUBLE_EQ(w.NearestObstacle({1.0, 3.0}, &dir), 1.0);
  EXPECT_DOUBLE_EQ(dir.x, 1.0);
  EXPECT_DOUBLE_EQ(dir.y, 0.0);
  // Near the top-right corner: top wall at 0.25 m, right wall at 0.5 m.
  EXPECT_DOUBLE_EQ(w.NearestObstacle({9.5, 7.75}, &dir), 0.25);
  EXPECT_DOUBLE_EQ(dir.x, 0.0);
  EXPECT_DOUBLE_EQ(dir.y, -1.0);
  // Outside the arena beyond a corner: distance to the corner point.
  EXPECT_DOUBLE_EQ(w.NearestObstacle({13.0, 12.0}, &dir), 5.0);
  EXPECT_NEAR(dir.x, 0.6, 1e-12);
  EXPECT_NEAR(dir.y, 0.8, 1e-12);
  // A wall is not a solid.
  EXPECT_FALSE(w.PointInsideSolid({5.0, 4.0}));
  EXPECT_FALSE(w.DiscOverlaps({0.5, 4.0}, 0.4));
  EXPECT_TRUE(w.DiscOverlaps({0.5, 4.0}, 0.6));
  EXPECT_DOUBLE_EQ(w.min_corner().x, 0.0);
  EXPECT_DOUBLE_EQ(w.min_corner().y, 0.0);
  EXPECT_DOUBLE_EQ(w.max_corner().x, 10.0);
  EXPECT_DOUBLE_EQ(w.max_corner().y, 8.0);
}

TEST(StaticWorldTest, RotatedBoxCornerAndFace) {
  StaticWorld w;
  const double ang = kPi / 6.0;  // 30°
  w.AddBox({{5.0, 5.0}, 1.0, 0.5, ang});
  w.Build();
  const double c = std::sqrt(3.0) / 2.0, s = 0.5;
  // Corner (+1, +0.5) in the box frame: world (5 + c - 0.25, 5 + 0.5 + 0.5c).
  const Vec2 corner(5.0 + c * 1.0 - s * 0.5, 5.0 + s * 1.0 + c * 0.5);
  // Point 0.4 m from the corner along the local diagonal (1,1)/√2: the
  // corner is the closest point.
  const double k = 0.4 / std::sqrt(2.0);
  const Vec2 diag_world(c * 1.0 - s * 1.0, s * 1.0 + c * 1.0);  // R·(1,1)
  const Vec2 p = corner + diag_world * k;
  Vec2 dir;
  EXPECT_NEAR(w.NearestObstacle(p, &dir), 0.4, 1e-12);
  EXPECT_NEAR(dir.x, diag_world.x / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(dir.y, diag_world.y / std::sqrt(2.0), 1e-12);
  // 0.3 m straight out of the local +x face at local y = 0.
  const Vec2 q(5.0 + c * 1.3, 5.0 + s * 1.3);
  EXPECT_NEAR(w.NearestObstacle(q, &dir), 0.3, 1e-12);
  EXPECT_NEAR(dir.x, c, 1e-12);
  EXPECT_NEAR(dir.y, s, 1e-12);
  // Bounds: the four rotated corners.
  EXPECT_NEAR(w.max_corner().x, 5.0 + c + 0.25, 1e-12);
  EXPECT_NEAR(w.max_corner().y, 5.0 + 0.5 + 0.5 * c, 1e-12);
  EXPECT_NEAR(w.min_corner().x, 5.0 - c - 0.25, 1e-12);
  // Four outline segments are exposed to the LiDAR.
  EXPECT_EQ(w.segments().size(), 4u);
}

TEST(StaticWorldTest, InsideBoxIsNegativeWithOutwardDirection) {
  StaticWorld w;
  w.AddBox({{5.0, 5.0}, 2.0, 1.0, 0.0});
  w.Build();
  Vec2 dir;
  // Local (0.5, 0.2): 1.5 m to the x faces, 0.8 m to the top face.
  EXPECT_NEAR(w.NearestObstacle({5.5, 5.2}, &dir), -0.8, 1e-12);
  EXPECT_DOUBLE_EQ(dir.x, 0.0);
  EXPECT_DOUBLE_EQ(dir.y, 1.0);
  EXPECT_TRUE(w.PointInsideSolid({5.5, 5.2}));
  EXPECT_TRUE(w.DiscOverlaps({5.5, 5.2}, 0.01));
  EXPECT_FALSE(w.PointInsideSolid({7.5, 5.2}));
  // Outside, 0.5 m left of the left face.
  EXPECT_NEAR(w.NearestObstacle({2.5, 5.0}, &dir), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(dir.x, -1.0);
}

TEST(StaticWorldTest, CircleInsideAndOutside) {
  StaticWorld w;
  w.AddCircle({{3.0, 3.0}, 1.0});
  w.Build();
  Vec2 dir;
  EXPECT_DOUBLE_EQ(w.NearestObstacle({3.25, 3.0}, &dir), -0.75);
  EXPECT_DOUBLE_EQ(dir.x, 1.0);
  EXPECT_DOUBLE_EQ(dir.y, 0.0);
  EXPECT_DOUBLE_EQ(w.NearestObstacle({3.0, 6.0}, &dir), 2.0);
  EXPECT_DOUBLE_EQ(dir.x, 0.0);
  EXPECT_DOUBLE_EQ(dir.y, 1.0);
  // 3-4-5 triangle: distance 5 - 1.
  EXPECT_DOUBLE_EQ(w.NearestObstacle({6.0, 7.0}, &dir), 4.0);
  EXPECT_NEAR(dir.x, 0.6, 1e-12);
  EXPECT_NEAR(dir.y, 0.8, 1e-12);
  EXPECT_TRUE(w.PointInsideSolid({3.5, 3.5}));
  EXPECT_FALSE(w.PointInsideSolid({3.8, 3.8}));  // √(0.64+0.64) = 1.13 > 1
  EXPECT_TRUE(w.DiscOverlaps({5.0, 3.0}, 1.01));
  EXPECT_FALSE(w.DiscOverlaps({5.0, 3.0}, 0.99));
}

TEST(StaticWorldTest, InvalidShapesAreIgnored) {
  StaticWorld w;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  w.AddBox({{nan, 1.0}, 1.0, 1.0, 0.0});
  w.AddBox({{1.0, 1.0}, 0.0, 1.0, 0.0});
  w.AddCircle({{1.0, 1.0}, -1.0});
  w.AddSegment({{1.0, 1.0}, {1.0, 1.0}});
  w.AddArena(nan, 3.0);
  w.Build();
  EXPECT_TRUE(w.segments().empty());
  EXPECT_TRUE(w.circles().empty());
  EXPECT_TRUE(std::isinf(w.NearestObstacle({0.0, 0.0}, nullptr)));
  EXPECT_TRUE(std::isinf(w.NearestObstacle({nan, 0.0}, nullptr)));
}

TEST(StaticWorldTest, Box2DMirrorHasOneFixturePerShape) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.AddBox({{2.0, 2.0}, 0.5, 0.5, 0.3});
  w.AddSegment({{4.0, 1.0}, {4.0, 3.0}});
  w.AddBox({{6.0, 6.0}, 0.5, 1.0, 0.0});
  w.AddCircle({{8.0, 2.0}, 0.4});
  w.Build();
  ASSERT_NE(w.box2d(), nullptr);
  int edges = 0, polys = 0, circles = 0;
  for (const b2Body* b = w.box2d()->GetBodyList(); b; b = b->GetNext()) {
    EXPECT_EQ(b->GetType(), b2_staticBody);
    for (const b2Fixture* f = b->GetFixtureList(); f; f = f->GetNext()) {
      switch (f->GetType()) {
        case b2Shape::e_edge:
          ++edges;
          break;
        case b2Shape::e_polygon:
          ++polys;
          break;
        case b2Shape::e_circle:
          ++circles;
          break;
        default:
          ADD_FAILURE() << "unexpected shape type";
      }
    }
  }
  EXPECT_EQ(edges, 5);  // 4 walls + 1 explicit segment
  EXPECT_EQ(polys, 2);
  EXPECT_EQ(circles, 1);
  EXPECT_EQ(w.segments().size(), 4u + 4u + 1u + 4u);
  EXPECT_TRUE(w.box2d()->GetGravity().LengthSquared() == 0.0f);
  // Point tests through Box2D agree with ours.
  for (const b2Fixture* f = w.box2d()->GetBodyList()->GetFixtureList(); f; f = f->GetNext()) {
    if (f->GetType() == b2Shape::e_polygon || f->GetType() == b2Shape::e_circle) {
      EXPECT_FALSE(f->TestPoint(b2Vec2(5.0f, 4.0f)));
    }
  }
  EXPECT_FALSE(w.PointInsideSolid({5.0, 4.0}));
  EXPECT_TRUE(w.PointInsideSolid({6.1, 6.9}));
}

// Brute force signed distance written independently of the implementation.
double BruteSigned(const std::vector<Segment>& segs, const std::vector<Circle>& circles,
                   const std::vector<BoxShape>& boxes, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : segs) {
    const Vec2 e = s.b - s.a;
    const double t = std::clamp((p - s.a).Dot(e) / e.SquaredNorm(), 0.0, 1.0);
    best = std::min(best, (p - (s.a + e * t)).Norm());
  }
  for (const Circle& c : circles) best = std::min(best, (p - c.c).Norm() - c.r);
  for (const BoxShape& b : boxes) {
    const Vec2 r = p - b.center;
    const double lx = std::cos(b.angle_rad) * r.x + std::sin(b.angle_rad) * r.y;
    const double ly = -std::sin(b.angle_rad) * r.x + std::cos(b.angle_rad) * r.y;
    const double px = b.half_x - std::abs(lx), py = b.half_y - std::abs(ly);
    if (px > 0 && py > 0) best = std::min(best, -std::min(px, py));
  }
  return best;
}

// Large worlds go through Box2D's tree: results must equal a brute force.
TEST(StaticWorldTest, LargeWorldTreeQueryMatchesBruteForce) {
  StaticWorld w;
  w.AddArena(40.0, 30.0);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> ux(1.0, 39.0), uy(1.0, 29.0), uh(0.1, 0.8), ua(0.0, kPi);
  std::vector<BoxShape> boxes;
  std::vector<Circle> circles;
  for (int i = 0; i < 80; ++i) {
    boxes.push_back({{ux(gen), uy(gen)}, uh(gen), uh(gen), ua(gen)});
    w.AddBox(boxes.back());
  }
  for (int i = 0; i < 20; ++i) {
    circles.push_back({{ux(gen), uy(gen)}, uh(gen)});
    w.AddCircle(circles.back());
  }
  w.Build();
  ASSERT_GT(w.segments().size() + w.circles().size(), 300u);
  int inside = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec2 p(ux(gen) * 1.2 - 4.0, uy(gen) * 1.2 - 3.0);
    Vec2 dir;
    const double d = w.NearestObstacle(p, &dir);
    ASSERT_NEAR(d, BruteSigned(w.segments(), circles, boxes, p), 1e-12) << p.x << "," << p.y;
    ASSERT_NEAR(dir.Norm(), 1.0, 1e-12);
    bool in = false;
    for (const auto& b : boxes) {
      const Vec2 r = p - b.center;
      const double lx = std::cos(b.angle_rad) * r.x + std::sin(b.angle_rad) * r.y;
      const double ly = -std::sin(b.angle_rad) * r.x + std::cos(b.angle_rad) * r.y;
      in = in || (std::abs(lx) < b.half_x && std::abs(ly) < b.half_y);
    }
    for (const auto& c : circles) in = in || (p - c.c).Norm() < c.r;
    ASSERT_EQ(w.PointInsideSolid(p), in);
    inside += in;
  }
  EXPECT_GT(inside, 0);
}

}  // namespace
}  // namespace navsafe
