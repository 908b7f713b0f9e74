#include "navsafe/common/guidance.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

namespace navsafe {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// A field larger than this (a huge map at a fine cell) is not built: the
// guide then hands the policy the goal, as without guidance.
constexpr int64_t kMaxCells = 1'000'000;  // 4 MB of field per env: 200 × 200 m at 0.2 m

double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  return (p - ClosestPointOnSegment(p, a, b)).Norm();
}

bool SegmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = (b - a).Cross(c - a), d2 = (b - a).Cross(d - a);
  const double d3 = (d - c).Cross(a - c), d4 = (d - c).Cross(b - c);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

double SegmentSegmentDistance(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  if (SegmentsCross(a, b, c, d)) return 0.0;
  return std::min(std::min(PointSegmentDistance(a, c, d), PointSegmentDistance(b, c, d)),
                  std::min(PointSegmentDistance(c, a, b), PointSegmentDistance(d, a, b)));
}

}  // namespace

bool SegmentClear(const StaticWorld& world, const Vec2& a, const Vec2& b, double clearance) {
  const double need = std::max(clearance, 1e-9);
  // a–b's bounding box grown by the clearance: a shape wholly outside it is
  // farther than `need` along an axis, so it is skipped without a distance
  // (the env asks this every step, and arena walls are nearly always out).
  const double x0 = std::min(a.x, b.x) - need, x1 = std::max(a.x, b.x) + need;
  const double y0 = std::min(a.y, b.y) - need, y1 = std::max(a.y, b.y) + need;
  for (const Segment& s : world.segments()) {
    if (std::max(s.a.x, s.b.x) < x0 || std::min(s.a.x, s.b.x) > x1 || std::max(s.a.y, s.b.y) < y0 ||
        std::min(s.a.y, s.b.y) > y1) {
      continue;
    }
    if (SegmentSegmentDistance(a, b, s.a, s.b) < need) return false;
  }
  for (const Circle& c : world.circles()) {
    if (c.c.x + c.r < x0 || c.c.x - c.r > x1 || c.c.y + c.r < y0 || c.c.y - c.r > y1) continue;
    if (PointSegmentDistance(c.c, a, b) < c.r + need) return false;
  }
  return true;
}

void GoalGuide::Reset(std::shared_ptr<const StaticWorld> world, const Vec2& goal,
                      const GuideOptions& o) {
  // A field depends on the world and the goal only: keep it when an episode
  // starts with the same two (scenario files replayed, a map's fixed goal).
  const bool same = planned_ && world == world_ && goal.x == goal_.x && goal.y == goal_.y &&
                    o.cell_m == o_.cell_m && o.path_clearance_m == o_.path_clearance_m;
  world_ = std::move(world);
  goal_ = goal;
  o_ = o;
  guiding_ = false;
  needed_ = false;
  if (!same) {
    planned_ = false;
    dist_.clear();
  }
}

int64_t GoalGuide::CellOf(const Vec2& p) const {
  const double fx = std::floor((p.x - origin_.x) / o_.cell_m);
  const double fy = std::floor((p.y - origin_.y) / o_.cell_m);
  if (!(fx >= 0 && fy >= 0 && fx < nx_ && fy < ny_)) return -1;
  return static_cast<int64_t>(fy) * nx_ + static_cast<int64_t>(fx);
}

Vec2 GoalGuide::CenterOf(int64_t cell) const {
  return {origin_.x + (static_cast<double>(cell % nx_) + 0.5) * o_.cell_m,
          origin_.y + (static_cast<double>(cell / nx_) + 0.5) * o_.cell_m};
}

void GoalGuide::Plan() {
  planned_ = true;
  dist_.clear();
  nx_ = ny_ = 0;
  if (!world_ || !(o_.cell_m > 0)) return;
  const double c = o_.cell_m, pad = o_.path_clearance_m + c;
  const Vec2 lo(std::min(world_->min_corner().x, goal_.x) - pad,
                std::min(world_->min_corner().y, goal_.y) - pad);
  const Vec2 hi(std::max(world_->max_corner().x, goal_.x) + pad,
                std::max(world_->max_corner().y, goal_.y) + pad);
  const double w = std::ceil((hi.x - lo.x) / c), h = std::ceil((hi.y - lo.y) / c);
  if (!(w > 0 && h > 0) || w * h > static_cast<double>(kMaxCells)) return;
  origin_ = lo;
  nx_ = static_cast<int>(w);
  ny_ = static_cast<int>(h);
  const int64_t n = static_cast<int64_t>(nx_) * ny_;

  // Blocked cells: centres nearer the geometry than the path clearance.
  std::vector<uint8_t> blocked(static_cast<size_t>(n), 0);
  const double r = o_.path_clearance_m;
  auto mark = [&](Vec2 bmin, Vec2 bmax, const std::function<bool(const Vec2&)>& near) {
    const int x0 = std::max(0, static_cast<int>(std::floor((bmin.x - lo.x) / c)));
    const int y0 = std::max(0, static_cast<int>(std::floor((bmin.y - lo.y) / c)));
    const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((bmax.x - lo.x) / c)));
    const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((bmax.y - lo.y) / c)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const int64_t k = static_cast<int64_t>(y) * nx_ + x;
        if (!blocked[k] && near(CenterOf(k))) blocked[k] = 1;
      }
    }
  };
  for (const Segment& s : world_->segments()) {
    mark(Vec2(std::min(s.a.x, s.b.x) - r, std::min(s.a.y, s.b.y) - r),
         Vec2(std::max(s.a.x, s.b.x) + r, std::max(s.a.y, s.b.y) + r),
         [&](const Vec2& p) { return PointSegmentDistance(p, s.a, s.b) < r; });
  }
  for (const Circle& ci : world_->circles()) {
    mark(Vec2(ci.c.x - ci.r - r, ci.c.y - ci.r - r), Vec2(ci.c.x + ci.r + r, ci.c.y + ci.r + r),
         [&](const Vec2& p) { return (p - ci.c).Norm() < ci.r + r; });
  }

  // Dijkstra from the goal, 8-connected, with integer step costs 5 and 7
  // (7/5 = 1.4 for √2) in a bucket queue (Dial): a few milliseconds for a
  // whole arena. A diagonal step needs both of its side cells free (no
  // cutting a corner). The goal's own cell is seeded even when blocked (a
  // goal close to a wall).
  dist_.assign(static_cast<size_t>(n), kInf);
  const int64_t g = CellOf(goal_);
  if (g < 0) return;
  constexpr uint32_t kSide = 5, kDiag = 7, kUnreached = 0xffffffffu;
  std::vector<uint32_t> cost(static_cast<size_t>(n), kUnreached);
  std::vector<std::vector<int64_t>> buckets(kDiag + 1);
  cost[g] = 0;
  buckets[0].push_back(g);
  size_t pending = 1;
  for (uint32_t d = 0; pending > 0; ++d) {
    auto& bucket = buckets[d % buckets.size()];
    for (size_t i = 0; i < bucket.size(); ++i) {
      const int64_t k = bucket[i];
      if (cost[k] != d) continue;  // reached more cheaply since
      const int x = static_cast<int>(k % nx_), y = static_cast<int>(k / nx_);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= nx_ || yy >= ny_) continue;
          const int64_t kk = static_cast<int64_t>(yy) * nx_ + xx;
          if (blocked[kk]) continue;
          const bool diagonal = dx != 0 && dy != 0;
          if (diagonal && (blocked[static_cast<int64_t>(y) * nx_ + xx] ||
                           blocked[static_cast<int64_t>(yy) * nx_ + x])) {
            continue;
          }
          const uint32_t nd = d + (diagonal ? kDiag : kSide);
          if (nd < cost[kk]) {
            cost[kk] = nd;
            buckets[nd % buckets.size()].push_back(kk);
            ++pending;
          }
        }
      }
    }
    pending -= bucket.size();
    bucket.clear();
  }
  const float unit = static_cast<float>(c / kSide);
  for (int64_t k = 0; k < n; ++k) {
    if (cost[k] != kUnreached) dist_[k] = static_cast<float>(cost[k]) * unit;
  }
}

Vec2 GoalGuide::Target(const Vec2& robot) {
  guiding_ = false;
  if (!world_ || !std::isfinite(robot.x) || !std::isfinite(robot.y)) return goal_;
  // In sight of the goal: the goal. Once an episode has needed the guide, the
  // goal must be in sight with the subgoals' clearance too, so that the robot
  // does not leave a door by a line that grazes its frame. (Clear with the
  // larger clearance is clear with the smaller: one test.)
  const double goal_clearance =
      needed_ ? std::max(o_.goal_clearance_m, o_.sight_clearance_m) : o_.goal_clearance_m;
  if (SegmentClear(*world_, robot, goal_, goal_clearance)) return goal_;
  needed_ = true;
  if (!planned_) Plan();
  if (dist_.empty()) return goal_;
  // The robot's cell, or the nearest reachable one around it (a robot close
  // to a wall sits in a blocked cell).
  int64_t cur = -1;
  const int64_t own = CellOf(robot);
  if (own >= 0 && std::isfinite(dist_[own])) {
    cur = own;
  } else {
    const double fx = std::floor((robot.x - origin_.x) / o_.cell_m);
    const double fy = std::floor((robot.y - origin_.y) / o_.cell_m);
    double best = std::numeric_limits<double>::infinity();
    for (int dy = -3; dy <= 3; ++dy) {
      for (int dx = -3; dx <= 3; ++dx) {
        const double x = fx + dx, y = fy + dy;
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_) continue;
        const int64_t k = static_cast<int64_t>(y) * nx_ + static_cast<int64_t>(x);
        const double away = (CenterOf(k) - robot).SquaredNorm();
        if (std::isfinite(dist_[k]) && away < best) {
          best = away;
          cur = k;
        }
      }
    }
  }
  if (cur < 0) return goal_;  // no path from here: leave it to the policy
  // Down the field, up to the lookahead.
  std::vector<int64_t>& path = path_;  // reused: no allocation per guided step
  path.assign(1, cur);
  double along = 0.0;
  while (dist_[cur] > 0.0f && along < o_.lookahead_m) {
    const int x = static_cast<int>(cur % nx_), y = static_cast<int>(cur / nx_);
    int64_t next = cur;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= nx_ || yy >= ny_) continue;
        const int64_t kk = static_cast<int64_t>(yy) * nx_ + xx;
        if (dist_[kk] < dist_[next]) next = kk;
      }
    }
    if (next == cur) break;
    along += (CenterOf(next) - CenterOf(cur)).Norm();
    cur = next;
    path.push_back(cur);
  }
  guiding_ = true;
  // The farthest path point in sight; when none is (the robot is closer to
  // a corner than the sight clearance), the path's first cell, the nearest
  // point that keeps the path's clearance.
  for (size_t i = path.size(); i-- > 1;) {
    const Vec2 p = CenterOf(path[i]);
    if (SegmentClear(*world_, robot, p, o_.sight_clearance_m)) return p;
  }
  return CenterOf(path[0]);
}

}  // namespace navsafe
