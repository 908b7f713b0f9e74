// The scenario generators' shared pieces (scenario.cpp, crowd_suite.cpp):
// spawn rules, path crossings and the random-episode generator. Internal to
// navsafe::common; pure functions of their arguments, thread-compatible.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "navsafe/common/scenario.h"

namespace navsafe {
namespace internal {

// Whether a human of class `cls` may spawn at `p`: clear of the robot's
// start by spawn_clearance_factor × its zone, of the goal by its zone, and
// of the first `n` humans placed (`placed`, `radii`) by their radii.
bool SpawnClear(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p,
                const std::vector<Vec2>& placed, const std::vector<double>& radii, size_t n);

// Whether a human of class `cls` may stand or walk at `p` as far as the
// geometry goes: outside every solid, and its spawn margin (half the wall
// margin plus its radius) from it.
bool ClearOfGeometry(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p);

// ClearOfGeometry, and SpawnClear of the first `n` humans placed.
bool StandingSpotFree(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p,
                      const std::vector<Vec2>& placed, const std::vector<double>& radii, size_t n);

// How CrossPaths sends walkers across the robot's start–goal segment.
struct CrossParams {
  double share = 0.0;      // per walking human, the probability to be sent
  double along_min = 0.3;  // the meeting point at [min, max] of the segment
  double along_max = 0.7;
  double lateral_m = 0.5;  // ... up to this far to either side of it
  // false: the crossing leg comes first, then the human's own waypoints;
  // true: the human walks back and forth across the way between its start
  // and the point beyond (the dense set).
  bool shuttle = false;
  // A slow walker starts at least this far from its meeting point [m].
  double min_approach_m = 1.5;
  // The meeting is timed for a robot at this share of its top speed.
  double speed_factor = 1.0;
  // The point beyond the way lies this far past the meeting point [m].
  double beyond_min_m = 3.0;
  double beyond_max_m = 8.0;
};

// Sends walking humans across the robot's way, each timed to meet the
// robot at its top speed (its own stream of the episode seed); a human
// whose crossing does not fit the world walks as before.
void CrossPaths(const Model& m, const CrossParams& cp, uint64_t seed, Scenario* s);

// The random episode of GenerateRandomScenario / the benchmark sets, before
// any crossing or standing pair is applied.
Status GenerateImpl(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                    int num_humans, bool round_robin, double standing_fraction, uint64_t seed,
                    Scenario* out);

// A straight start–goal segment of `len` m in `world` (random place and
// direction), both ends `margin` m inside its bounds and from its geometry.
// Sets s->robot_start and s->goal; false when none fits in a bounded number
// of tries.
bool PlaceSegment(const StaticWorld& world, double len, double margin, Rng* rng, Scenario* s,
                  Vec2* dir = nullptr);

// A crowd-suite family's episode (SetFamily kCircle .. kCrowd) or the dense
// set's (crowd_suite.cpp).
Status GenerateSuiteScenario(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                             const BenchmarkSet& set, uint64_t seed, Scenario* out);

}  // namespace internal
}  // namespace navsafe
