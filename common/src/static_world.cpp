// StaticWorld: flat segment/circle copy of the static geometry plus the same
// shapes as static bodies of a Box2D world (gravity 0).
//
// Distance convention of NearestObstacle (a signed distance to the solids):
//   - walls/explicit segments are thin: distance >= 0, away_dir points from the
//     closest point of the segment towards p;
//   - boxes and circles are solid: outside, the distance to their outline and
//     the direction from the closest outline point towards p; inside, the
//     distance is NEGATIVE (minus the penetration depth) and away_dir points
//     out of the solid along the shortest way out.
// In both cases away_dir is the gradient of the returned distance, so pushing
// a pedestrian along it always increases its clearance.
#include "navsafe/common/static_world.h"

#include <box2d/box2d.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace navsafe {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Above this many objects, queries go through Box2D's AABB tree instead of a
// linear loop (a linear loop over ~100 objects is faster than the tree).
constexpr size_t kTreeThreshold = 96;

// Fixture user data: (index << 2) | kind. 0 means "not ours" (e.g. the
// temporary pedestrian discs of the reference LiDAR).
enum FixtureKind : uintptr_t { kKindSegment = 1, kKindBox = 2, kKindCircle = 3 };

bool Finite(const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// Closest candidate so far.
struct Nearest {
  double d = kInf;
  Vec2 dir{0.0, 0.0};
  void Offer(double dist, const Vec2& dir_) {
    if (dist < d) {
      d = dist;
      dir = dir_;
    }
  }
};

void OfferSegment(const Segment& s, const Vec2& p, Nearest* best) {
  const Vec2 v = p - ClosestPointOnSegment(p, s.a, s.b);
  const double d = v.Norm();
  if (d >= best->d) return;
  if (d > 0.0) {
    best->Offer(d, v * (1.0 / d));
  } else {
    // p lies on the segment: any normal is a valid gradient.
    const Vec2 e = s.b - s.a;
    const double len = e.Norm();
    best->Offer(0.0, len > 0.0 ? Vec2(-e.y / len, e.x / len) : Vec2(1.0, 0.0));
  }
}

void OfferCircle(const Circle& c, const Vec2& p, Nearest* best) {
  const Vec2 v = p - c.c;
  const double n = v.Norm();
  const double d = n - c.r;
  if (d >= best->d) return;
  best->Offer(d, n > 0.0 ? v * (1.0 / n) : Vec2(1.0, 0.0));
}

// Box outline edges are offered as segments separately; this adds the
// negative distance when p is strictly inside.
void OfferBoxInterior(const BoxShape& b, const Vec2& p, Nearest* best) {
  const double cs = std::cos(b.angle_rad), sn = std::sin(b.angle_rad);
  const Vec2 r = p - b.center;
  const double lx = cs * r.x + sn * r.y;
  const double ly = -sn * r.x + cs * r.y;
  const double px = b.half_x - std::abs(lx);
  const double py = b.half_y - std::abs(ly);
  if (px <= 0.0 || py <= 0.0) return;
  if (px <= py) {
    const double s = lx >= 0.0 ? 1.0 : -1.0;
    best->Offer(-px, Vec2(s * cs, s * sn));
  } else {
    const double s = ly >= 0.0 ? 1.0 : -1.0;
    best->Offer(-py, Vec2(-s * sn, s * cs));
  }
}

bool InsideBox(const BoxShape& b, const Vec2& p) {
  const double cs = std::cos(b.angle_rad), sn = std::sin(b.angle_rad);
  const Vec2 r = p - b.center;
  const double lx = cs * r.x + sn * r.y;
  const double ly = -sn * r.x + cs * r.y;
  return std::abs(lx) < b.half_x && std::abs(ly) < b.half_y;
}

// Collects our fixtures overlapping an AABB.
class CollectCallback : public b2QueryCallback {
 public:
  explicit CollectCallback(std::vector<uintptr_t>* out) : out_(out) {}
  bool ReportFixture(b2Fixture* f) override {
    const uintptr_t tag = f->GetUserData().pointer;
    if (tag != 0) out_->push_back(tag);
    return true;
  }

 private:
  std::vector<uintptr_t>* out_;
};

void QueryTree(const b2World& w, const Vec2& p, double half, std::vector<uintptr_t>* out) {
  out->clear();
  b2AABB aabb;
  aabb.lowerBound.Set(static_cast<float>(p.x - half), static_cast<float>(p.y - half));
  aabb.upperBound.Set(static_cast<float>(p.x + half), static_cast<float>(p.y + half));
  CollectCallback cb(out);
  w.QueryAABB(&cb, aabb);
}

}  // namespace

Vec2 ClosestPointOnSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 e = b - a;
  const double len2 = e.SquaredNorm();
  double t = len2 > 0.0 ? (p - a).Dot(e) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  return a + e * t;
}

StaticWorld::StaticWorld() = default;
StaticWorld::~StaticWorld() = default;

namespace {
// Grows [mn, mx] by q; `empty` marks that no point was added yet.
void Extend(bool empty, const Vec2& q, Vec2* mn, Vec2* mx) {
  if (empty) {
    *mn = q;
    *mx = q;
    return;
  }
  mn->x = std::min(mn->x, q.x);
  mn->y = std::min(mn->y, q.y);
  mx->x = std::max(mx->x, q.x);
  mx->y = std::max(mx->y, q.y);
}
}  // namespace

void StaticWorld::AddArena(double width_m, double height_m) {
  if (!(std::isfinite(width_m) && std::isfinite(height_m) && width_m > 0.0 && height_m > 0.0)) {
    spdlog::warn("StaticWorld::AddArena: ignoring invalid size {} x {}", width_m, height_m);
    return;
  }
  const Vec2 c00(0.0, 0.0), c10(width_m, 0.0), c11(width_m, height_m), c01(0.0, height_m);
  AddSegment({c00, c10});
  AddSegment({c10, c11});
  AddSegment({c11, c01});
  AddSegment({c01, c00});
}

void StaticWorld::AddBox(const BoxShape& box) {
  if (!(Finite(box.center) && std::isfinite(box.angle_rad) && std::isfinite(box.half_x) &&
        std::isfinite(box.half_y) && box.half_x > 0.0 && box.half_y > 0.0)) {
    spdlog::warn("StaticWorld::AddBox: ignoring invalid box at ({}, {}) half ({}, {})",
                 box.center.x, box.center.y, box.half_x, box.half_y);
    return;
  }
  const double cs = std::cos(box.angle_rad), sn = std::sin(box.angle_rad);
  const Vec2 ax(cs * box.half_x, sn * box.half_x);
  const Vec2 ay(-sn * box.half_y, cs * box.half_y);
  // Counter-clockwise corners.
  std::vector<Vec2> poly = {box.center - ax - ay, box.center + ax - ay, box.center + ax + ay,
                            box.center - ax + ay};
  bool empty = segments_.empty() && circles_.empty();
  for (const Vec2& q : poly) {
    Extend(empty, q, &min_, &max_);
    empty = false;
  }
  for (size_t i = 0; i < 4; ++i) segments_.push_back({poly[i], poly[(i + 1) % 4]});
  boxes_.push_back(box);
  polygons_.push_back(std::move(poly));
}

void StaticWorld::AddCircle(const Circle& circle) {
  if (!(Finite(circle.c) && std::isfinite(circle.r) && circle.r > 0.0)) {
    spdlog::warn("StaticWorld::AddCircle: ignoring invalid circle at ({}, {}) r {}", circle.c.x,
                 circle.c.y, circle.r);
    return;
  }
  const bool empty = segments_.empty() && circles_.empty();
  Extend(empty, circle.c - Vec2(circle.r, circle.r), &min_, &max_);
  Extend(false, circle.c + Vec2(circle.r, circle.r), &min_, &max_);
  circles_.push_back(circle);
}

void StaticWorld::AddSegment(const Segment& seg) {
  if (!(Finite(seg.a) && Finite(seg.b)) || (seg.b - seg.a).SquaredNorm() <= 0.0) {
    spdlog::warn("StaticWorld::AddSegment: ignoring invalid segment ({}, {})-({}, {})", seg.a.x,
                 seg.a.y, seg.b.x, seg.b.y);
    return;
  }
  const bool empty = segments_.empty() && circles_.empty();
  Extend(empty, seg.a, &min_, &max_);
  Extend(false, seg.b, &min_, &max_);
  segments_.push_back(seg);
}

void StaticWorld::Build() {
  b2_ = std::make_unique<b2World>(b2Vec2(0.0f, 0.0f));
  b2BodyDef bd;
  bd.type = b2_staticBody;
  b2Body* body = b2_->CreateBody(&bd);

  auto v = [](const Vec2& q) { return b2Vec2(static_cast<float>(q.x), static_cast<float>(q.y)); };
  auto same = [](const Segment& s, const Vec2& a, const Vec2& b) {
    return s.a.x == a.x && s.a.y == a.y && s.b.x == b.x && s.b.y == b.y;
  };

  // segments_ holds, in insertion order, explicit segments and runs of four
  // box edges (in the same order as polygons_). Walk both in step so that box
  // edges become part of their polygon, not separate Box2D edges.
  size_t next_box = 0;
  for (size_t i = 0; i < segments_.size();) {
    if (next_box < polygons_.size() && i + 4 <= segments_.size()) {
      const auto& poly = polygons_[next_box];
      bool match = true;
      for (size_t k = 0; k < 4 && match; ++k)
        match = same(segments_[i + k], poly[k], poly[(k + 1) % 4]);
      if (match) {
        const BoxShape& bx = boxes_[next_box];
        b2PolygonShape shape;
        shape.SetAsBox(static_cast<float>(bx.half_x), static_cast<float>(bx.half_y), v(bx.center),
                       static_cast<float>(bx.angle_rad));
        b2FixtureDef fd;
        fd.shape = &shape;
        fd.userData.pointer = (static_cast<uintptr_t>(next_box) << 2) | kKindBox;
        body->CreateFixture(&fd);
        ++next_box;
        i += 4;
        continue;
      }
    }
    b2EdgeShape edge;
    edge.SetTwoSided(v(segments_[i].a), v(segments_[i].b));
    b2FixtureDef fd;
    fd.shape = &edge;
    fd.userData.pointer = (static_cast<uintptr_t>(i) << 2) | kKindSegment;
    body->CreateFixture(&fd);
    ++i;
  }
  for (size_t i = 0; i < circles_.size(); ++i) {
    b2CircleShape shape;
    shape.m_p = v(circles_[i].c);
    shape.m_radius = static_cast<float>(circles_[i].r);
    b2FixtureDef fd;
    fd.shape = &shape;
    fd.userData.pointer = (static_cast<uintptr_t>(i) << 2) | kKindCircle;
    body->CreateFixture(&fd);
  }
}

double StaticWorld::NearestObstacle(const Vec2& p, Vec2* away_dir) const {
  Nearest best;
  if (!Finite(p)) {
    if (away_dir) *away_dir = Vec2(0.0, 0.0);
    return kInf;
  }
  const size_t n_obj = segments_.size() + circles_.size();
  if (b2_ == nullptr || n_obj <= kTreeThreshold) {
    // Linear scan (small worlds, or before Build()).
    for (const Segment& s : segments_) OfferSegment(s, p, &best);
    for (const Circle& c : circles_) OfferCircle(c, p, &best);
    for (const BoxShape& b : boxes_) OfferBoxInterior(b, p, &best);
  } else {
    // Growing AABB queries: every shape within distance `half` of p has its
    // AABB overlapping the query square, so a best distance <= half is exact.
    const Vec2 ext = max_ - min_;
    const double reach =
        ext.Norm() + std::max({min_.x - p.x, p.x - max_.x, min_.y - p.y, p.y - max_.y, 0.0}) * 2.0 +
        1.0;
    std::vector<uintptr_t> tags;
    for (double half = 1.0;; half *= 2.0) {
      QueryTree(*b2_, p, half, &tags);
      best = Nearest();
      for (uintptr_t tag : tags) {
        const size_t idx = tag >> 2;
        switch (tag & 3) {
          case kKindSegment:
            OfferSegment(segments_[idx], p, &best);
            break;
          case kKindCircle:
            OfferCircle(circles_[idx], p, &best);
            break;
          case kKindBox: {
            const auto& poly = polygons_[idx];
            for (size_t k = 0; k < 4; ++k) OfferSegment({poly[k], poly[(k + 1) % 4]}, p, &best);
            OfferBoxInterior(boxes_[idx], p, &best);
            break;
          }
          default:
            break;
        }
      }
      if (best.d <= half) break;
      if (half > reach) {
        // Everything is within the square by now; only reached when the
        // world is empty of our fixtures.
        break;
      }
    }
  }
  if (away_dir) *away_dir = best.dir;
  return best.d;
}

bool StaticWorld::DiscOverlaps(const Vec2& p, double r) const {
  return NearestObstacle(p, nullptr) < r;
}

bool StaticWorld::PointInsideSolid(const Vec2& p) const {
  if (!Finite(p)) return false;
  if (b2_ == nullptr || boxes_.size() + circles_.size() <= kTreeThreshold) {
    for (const BoxShape& b : boxes_)
      if (InsideBox(b, p)) return true;
    for (const Circle& c : circles_)
      if ((p - c.c).SquaredNorm() < c.r * c.r) return true;
    return false;
  }
  std::vector<uintptr_t> tags;
  QueryTree(*b2_, p, 1e-6, &tags);
  for (uintptr_t tag : tags) {
    const size_t idx = tag >> 2;
    if ((tag & 3) == kKindBox && InsideBox(boxes_[idx], p)) return true;
    if ((tag & 3) == kKindCircle &&
        (p - circles_[idx].c).SquaredNorm() < circles_[idx].r * circles_[idx].r)
      return true;
  }
  return false;
}

}  // namespace navsafe
