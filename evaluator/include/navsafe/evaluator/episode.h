// EpisodeAccumulator: the per-episode metrics of SPEC §8, computed from the
// ground-truth samples of one episode (never from what the planner says).
//
// Conventions (docs/evaluation.md):
//  * min distance per class: minimum robot–human centre distance over every
//    accepted sample (the reset state included) and every human of the class;
//  * zone time per class, counted over post-step states only (samples with
//    step >= 1, as the per-step rewards are), in four flavours:
//      human-steps static / dynamic  (the authors': two elders in their zones
//                                     in one step count twice)
//      any-steps   static / dynamic  (the plain one: a step counts once when
//                                     any human of the class has the robot
//                                     in its zone)
//    seconds = steps × dt (sim seconds);
//    membership comes from the samples' flags, or, when the info carries the
//    classes' static zone radii, from the evaluator's own geometry (SPEC §4;
//    disagreements with the flags are counted);
//  * path length: sum of robot displacements between consecutive samples;
//  * time to goal: steps × dt;
//  * start–goal distance: straight line from the first sample's robot
//    position to the goal (the shortest path in an open arena; with walls
//    a lower bound of it);
//  * geometric contact: the robot disc overlaps a human disc (centre distance
//    < r_a + r_h) or given static geometry; compared with the server's laser
//    outcome (kCollision) to count disagreements;
//  * collision attribution (server outcome kCollision only): at the last
//    accepted sample, the object nearest the robot's centre (a human's body,
//    a wall, an obstacle) and, for a human, who closed in: the robot's and
//    the human's velocity along the line of centres; pedestrian-driven when
//    the human's closing speed exceeds the robot's (the robot is invisible
//    to pedestrians by default, SPEC §3);
//  * continuity: samples must carry steps first_step, first_step+1, ... up to
//    the server's final step count. A gap, a missing head or tail marks the
//    episode incomplete: it is reported but excluded from rates and means.
//
// Not thread-safe: one caller per accumulator. Reusable: Start() clears it
// and keeps its buffers.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/sample.h"

namespace navsafe {
namespace eval {

struct MetricsConfig {
  // Fig. 4's safety threshold [m]: "came closer than" flag per class.
  double closer_threshold_m = 1.5;
  // Samples with a coordinate beyond this magnitude are malformed [m].
  double max_abs_coord_m = 1e5;
  // Largest plausible body radius [m] / speed [m/s] of a sample.
  double max_radius_m = 50.0;
  double max_speed_mps = 100.0;
  // Largest class index accepted when EpisodeInfo::class_names is empty
  // (classes are then named "class<i>").
  int32_t max_classes = 64;
  // With EpisodeInfo::class_static_zone_m given: true = our own zone
  // geometry drives the zone times (the flags are only compared), false =
  // the samples' flags drive them.
  bool zones_from_geometry = true;
};

// SPEC §4 zone tests on plain numbers (pure; exposed for tests). Strict
// radius; the sector includes its edges.
bool InStaticZone(const Vec2& human, const Vec2& robot, double d_sz_m);
bool InDynamicZone(const Vec2& human, const Vec2& vel, const Vec2& robot, double d_sz_m,
                   const ZoneParams& z);
Status ValidateMetricsConfig(const MetricsConfig& c);

enum class SampleVerdict {
  kAccepted = 0,  // fed into the metrics
  kGap,           // fed, but steps are missing before it: episode incomplete
  kDuplicate,     // step already seen (or older): dropped
  kMalformed,     // NaN/inf, out-of-range class or value: dropped, counted
  kNotStarted,    // no Start() yet, or after End(): dropped
};
const char* SampleVerdictName(SampleVerdict v);

// Per class, one episode.
struct ClassEpisodeStats {
  bool present = false;     // any human of the class in any sample
  int32_t count = 0;        // humans of the class (max over samples)
  double min_dist_m = 0.0;  // valid when present
  // Centre distance to the nearest human of the class in the episode's
  // first and last accepted samples (the robot at its start, and where it
  // ended: at the goal for a success); NaN when the class is absent there.
  double start_dist_m = std::numeric_limits<double>::quiet_NaN();
  double end_dist_m = std::numeric_limits<double>::quiet_NaN();
  int64_t human_steps_static = 0;      // authors' convention, static zone
  int64_t human_steps_dynamic = 0;     // authors' convention, dynamic zone
  int64_t any_steps_static = 0;        // plain convention, static zone
  int64_t any_steps_dynamic = 0;       // plain convention, dynamic zone
  bool closer_than_threshold = false;  // min_dist_m < closer_threshold_m
};

enum class Disagreement { kNone = 0, kLaserOnly, kGeometryOnly };
const char* DisagreementName(Disagreement d);

// What a collision episode ended against (docs/evaluation.md, "Collision
// attribution").
enum class CollisionObject { kNone = 0, kHuman, kStatic };
const char* CollisionObjectName(CollisionObject o);
bool ParseCollisionObjectName(const std::string& s, CollisionObject* out);

struct CollisionAttribution {
  CollisionObject with = CollisionObject::kNone;
  int32_t class_index = -1;  // the human's class (kHuman)
  // Velocities along the line of centres at the collision sample [m/s],
  // positive = closing in: the robot's towards the human, the human's
  // towards the robot. NaN unless kHuman.
  double robot_closing_mps = std::numeric_limits<double>::quiet_NaN();
  double human_closing_mps = std::numeric_limits<double>::quiet_NaN();
  double robot_speed_mps = std::numeric_limits<double>::quiet_NaN();  // applied |v|
  // The human closed in faster than the robot did.
  bool pedestrian_driven() const {
    return with == CollisionObject::kHuman && human_closing_mps > robot_closing_mps;
  }
};

struct EpisodeResult {
  EpisodeKey key;
  uint64_t seed = 0;
  std::string scenario;
  Outcome outcome = Outcome::kRunning;  // the server's
  bool complete = false;
  std::string incomplete_reason;  // empty when complete
  int32_t steps = 0;              // steps taken (server's count, else last sample)
  double dt_s = 0.1;
  double time_s = 0.0;                                             // steps × dt
  double path_length_m = 0.0;                                      // ours, from the samples
  double start_goal_m = std::numeric_limits<double>::quiet_NaN();  // straight line, first sample
  double server_path_length_m = 0.0;                               // NaN when not reported
  std::vector<std::string> class_names;                            // index -> name
  std::vector<ClassEpisodeStats> classes;                          // per class index
  int64_t samples = 0;                                             // accepted
  int64_t duplicates = 0;
  int64_t malformed = 0;
  int64_t gaps = 0;           // number of gaps (not missing steps)
  int64_t contact_steps = 0;  // samples with geometric contact
  int32_t first_contact_step = -1;
  int64_t server_contact_mismatches = 0;  // samples where our contact != server's flag
  int64_t zone_flag_mismatches = 0;       // human-samples where our zone test != the flags
  Disagreement disagreement = Disagreement::kNone;
  CollisionAttribution collision;  // set for outcome kCollision

  bool success() const { return outcome == Outcome::kSuccess; }
  // The class name of the person a collision hit; "" for none, static
  // geometry, or a class index out of range.
  const std::string& CollisionClassName() const;
  double ZoneSeconds(int64_t steps_in_zone) const { return dt_s * double(steps_in_zone); }
};

class EpisodeAccumulator {
 public:
  explicit EpisodeAccumulator(MetricsConfig cfg = MetricsConfig());

  // Begins an episode; clears everything from the previous one. Rejects an
  // invalid info (dt <= 0, NaN goal, ...) with a Status naming the field.
  Status Start(const EpisodeKey& key, const EpisodeInfo& info);
  // Feeds one sample (any order of arrival is tolerated as described above).
  SampleVerdict Add(const WorldSample& s);
  // The server's verdict. Returns the finished result (also via result()).
  const EpisodeResult& End(const EpisodeEnd& end);
  // Ends the episode as incomplete (the server died, the evaluator gave up
  // waiting): counted neither as success nor collision.
  const EpisodeResult& Abort(const std::string& reason);

  bool started() const { return started_; }
  bool ended() const { return ended_; }
  // Highest step accepted so far, -1 when none.
  int32_t last_step() const { return last_step_; }
  const EpisodeInfo& info() const { return info_; }
  const EpisodeResult& result() const { return result_; }

  // True when `s` is well-formed for this episode (finite, classes in range).
  bool SampleValid(const WorldSample& s) const;

 private:
  void Finish();
  bool Contact(const WorldSample& s) const;
  void AttributeCollision();

  MetricsConfig cfg_;
  EpisodeInfo info_;
  EpisodeResult result_;
  bool started_ = false;
  bool ended_ = false;
  bool dynamic_classes_ = false;  // class_names was empty
  bool own_zones_ = false;        // class_static_zone_m given
  int32_t first_seen_step_ = -1;
  int32_t last_step_ = -1;
  Vec2 last_pos_;
  WorldSample last_;                // the last accepted sample (for collision attribution)
  std::vector<double> min_d2_;      // per class, squared
  std::vector<uint8_t> in_static_;  // per class, scratch for one sample
  std::vector<uint8_t> in_dynamic_;
};

}  // namespace eval
}  // namespace navsafe
