// GoalGuide: global guidance for a local policy among static geometry
// (docs/configuration.md, observation.goal_guidance). The paper's policy
// sees only the goal and its own scan, so a wall between it and the goal
// (a partition with a door, a large block) leaves it pushing against the
// wall. When the straight line from the robot to its goal crosses static
// geometry, the guide hands the observation a subgoal instead: the
// farthest point, in sight of the robot with clearance, of the shortest
// grid path to the goal (a distance field over the world, built the first
// time it is needed in an episode). In sight of the goal, the target is the
// goal itself, so in an empty arena nothing changes. People are not static
// geometry: avoiding them stays the policy's job. Rewards and outcomes keep
// the true goal.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "navsafe/common/static_world.h"
#include "navsafe/common/types.h"

namespace navsafe {

struct GuideOptions {
  double cell_m = 0.2;             // grid resolution of the distance field
  double path_clearance_m = 0.45;  // grid cells nearer the geometry are blocked
  double sight_clearance_m = 0.4;  // a subgoal must be in sight with this clearance
  double goal_clearance_m = 0.2;   // the goal is in sight with this clearance (and,
                                   // once the guide was needed, sight_clearance_m)
  double lookahead_m = 8.0;        // how far along the path a subgoal may lie
};

// True when the segment a–b keeps at least `clearance` from every segment
// and circle of `world` (0: does not touch them).
bool SegmentClear(const StaticWorld& world, const Vec2& a, const Vec2& b, double clearance);

class GoalGuide {
 public:
  // A new episode: the world and the goal. Cheap: nothing is planned yet.
  void Reset(std::shared_ptr<const StaticWorld> world, const Vec2& goal, const GuideOptions& o);
  // Where the policy should steer from `robot`: the goal, or a subgoal when
  // the goal is out of sight (see above). The goal also when no path exists.
  Vec2 Target(const Vec2& robot);
  // Whether the last Target was a subgoal; whether a field has been built
  // (for this world and goal, possibly in an earlier episode: an episode's
  // targets never depend on the episodes before it).
  bool guiding() const { return guiding_; }
  bool planned() const { return planned_; }

 private:
  void Plan();
  int64_t CellOf(const Vec2& p) const;  // -1 outside the grid
  Vec2 CenterOf(int64_t cell) const;

  std::shared_ptr<const StaticWorld> world_;
  Vec2 goal_;
  GuideOptions o_;
  bool planned_ = false;  // the field is built (kept across episodes of one world and goal)
  bool needed_ = false;   // this episode has lost sight of the goal once
  bool guiding_ = false;
  Vec2 origin_;
  int nx_ = 0, ny_ = 0;
  std::vector<float> dist_;    // path length to the goal [m]; +inf: blocked or unreachable
  std::vector<int64_t> path_;  // Target's scratch: the cells down the field
};

}  // namespace navsafe
