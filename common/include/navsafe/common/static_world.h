// StaticWorld: the static geometry of one episode (arena walls, map shapes,
// obstacles). Box2D 2.4 holds it (queries, the reference ray caster); a flat
// copy as segments and circles feeds our fast LiDAR and the pedestrians'
// obstacle force. Built once per map/scenario, then immutable: const methods
// are thread-safe.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/common/types.h"

class b2World;

namespace navsafe {

struct Segment {
  Vec2 a, b;
};
// The point of segment a–b closest to p (a when the segment is a point).
Vec2 ClosestPointOnSegment(const Vec2& p, const Vec2& a, const Vec2& b);

struct Circle {
  Vec2 c;
  double r = 0.0;
};

// A rotated box, circle or explicit polygon outline (map shapes).
struct BoxShape {
  Vec2 center;
  double half_x = 0.0, half_y = 0.0, angle_rad = 0.0;
};

class StaticWorld {
 public:
  StaticWorld();
  ~StaticWorld();
  StaticWorld(const StaticWorld&) = delete;
  StaticWorld& operator=(const StaticWorld&) = delete;

  // Closed rectangular arena [0,w]×[0,h] as four wall segments.
  void AddArena(double width_m, double height_m);
  void AddBox(const BoxShape& box);
  void AddCircle(const Circle& circle);
  void AddSegment(const Segment& seg);
  // Finish construction: creates the Box2D bodies. Must be called once after
  // the Add* calls and before queries.
  void Build();

  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<Circle>& circles() const { return circles_; }
  // Axis-aligned bounds of all geometry [m].
  Vec2 min_corner() const { return min_; }
  Vec2 max_corner() const { return max_; }

  // Distance from p to the nearest static geometry, and the unit vector from
  // that closest point towards p. Returns +inf when there is no geometry.
  double NearestObstacle(const Vec2& p, Vec2* away_dir) const;
  // True when a disc of radius r at p overlaps any static geometry.
  bool DiscOverlaps(const Vec2& p, double r) const;
  // True when p is inside a solid box/circle (not only near a wall).
  bool PointInsideSolid(const Vec2& p) const;

  // The Box2D world holding the same geometry (reference ray casts, tests).
  const b2World* box2d() const { return b2_.get(); }
  b2World* mutable_box2d() { return b2_.get(); }

 private:
  std::vector<Segment> segments_;
  std::vector<Circle> circles_;
  std::vector<BoxShape> boxes_;
  std::vector<std::vector<Vec2>> polygons_;  // closed outlines (boxes)
  Vec2 min_, max_;
  std::unique_ptr<b2World> b2_;
};

// ROS map_server map (YAML + PGM occupancy grid). Occupied cells are merged
// into few axis-aligned boxes (greedy row runs merged vertically), added to
// `world`. Errors name the file and what is wrong (missing key, truncated
// PGM, bad header, NaN).
Status LoadRosMap(const std::string& yaml_path, StaticWorld* world);

}  // namespace navsafe
