// Aggregator: SPEC §8's per-planner report from finished episodes.
//
//  * rates (success / collision / timeout / error) over complete episodes,
//    with Wilson 95% intervals; incomplete episodes are listed, never rated;
//  * time to goal and path length: successful complete episodes, t interval;
//  * path efficiency l / max(p, l) over the successes, and SPL (Anderson et
//    al. 2018: success weighted by it, over every complete episode), with l
//    the straight start–goal distance and p the path length;
//  * per class: mean over complete episodes in which the class is present
//    (absent classes do not enter that class's means) of the minimum centre
//    distance, of the zone time in each convention, and the share of those
//    episodes that came closer than the threshold (Fig. 4, "of the runs");
//  * collisions by what they hit (a class, static geometry) and how many of
//    the human ones the pedestrian drove (EpisodeResult::collision);
//  * d_avg / t_avg: the mean over classes of the per-class means (Table I),
//    with a bootstrap interval over episodes.
// The zone time of Table I ("own") is the authors' convention: human-steps in
// the row's own reward zone (static for raw and sz, dynamic for dz).
//
// Not thread-safe: one caller.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/episode.h"
#include "navsafe/evaluator/stats.h"

namespace navsafe {
namespace eval {

enum class ZoneKind { kStatic = 0, kDynamic = 1 };
const char* ZoneKindName(ZoneKind z);

// The planner variants of the paper and their own reward's zone.
// "raw" and "sz" -> static, "dz" -> dynamic; anything else -> static.
ZoneKind OwnZoneOfVariant(const std::string& variant);

enum class MeanInterval { kStudentT = 0, kBootstrap = 1 };

struct AggregateConfig {
  std::string label = "ours";   // planner name in tables and plots
  std::string variant = "raw";  // raw | sz | dz (decides the own zone)
  std::string profile;          // "table1", "paper" (for the report)
  std::string set_name;         // "benchmark-7", "hard-15", scenario set
  MeanInterval mean_interval = MeanInterval::kStudentT;
  int bootstrap_resamples = 2000;  // for d_avg / t_avg (and means if kBootstrap)
  uint64_t bootstrap_seed = 1;
  double closer_threshold_m = 1.5;  // informational: the flag is per episode
};

// Zone time in its four flavours [s per episode].
struct ZoneTimes {
  Estimate human_static_s;
  Estimate human_dynamic_s;
  Estimate any_static_s;
  Estimate any_dynamic_s;
};

struct ClassAggregate {
  std::string name;
  int64_t episodes_present = 0;  // complete episodes with the class present
  Estimate min_dist_m;
  Estimate zone_own_s;  // Table I: human-steps in the own zone
  ZoneTimes zone;
  Estimate closer_rate;                      // share of runs with min distance < threshold
  int64_t collisions = 0;                    // complete collision episodes against this class
  int64_t collisions_pedestrian_driven = 0;  // ... of them the person closed in faster
  std::vector<double> min_dists_m;           // per episode (for distribution plots)
};

struct AggregateResult {
  AggregateConfig config;
  ZoneKind own_zone = ZoneKind::kStatic;
  int64_t episodes = 0;  // all finished episodes
  int64_t complete = 0;
  int64_t incomplete = 0;
  int64_t success = 0, collision = 0, timeout = 0, error = 0;
  Estimate success_rate, collision_rate, timeout_rate;
  Estimate time_to_goal_s;   // successes, sim seconds (steps × dt)
  Estimate steps_to_goal;    // successes, steps
  Estimate path_length_m;    // successes
  Estimate path_efficiency;  // successes: l / max(p, l), l = straight start–goal distance
  Estimate spl;              // complete episodes: success × l / max(p, l)
  std::vector<ClassAggregate> classes;
  Estimate d_avg_m;                  // mean over present classes of min_dist_m
  Estimate t_avg_s;                  // mean over present classes of zone_own_s
  double t_avg_any_static_s = 0.0;   // plain convention, static zone
  double t_avg_any_dynamic_s = 0.0;  // plain convention, dynamic zone
  // Collision attribution over the complete collision episodes.
  int64_t collisions_human = 0;
  int64_t collisions_static = 0;
  int64_t collisions_pedestrian_driven = 0;  // of collisions_human
  int64_t laser_only = 0;                    // server collision without geometric contact
  int64_t geometry_only = 0;                 // geometric contact without a server collision
  int64_t server_contact_mismatches = 0;
  int64_t zone_flag_mismatches = 0;
  int64_t samples = 0, duplicates = 0, malformed = 0, gaps = 0;
  int64_t rejected_samples = 0;  // dropped before reaching an episode (set by the caller)
  // Index into classes by name, or -1.
  int ClassIndex(const std::string& name) const;
};

class Aggregator {
 public:
  explicit Aggregator(AggregateConfig cfg = AggregateConfig()) : cfg_(std::move(cfg)) {}
  void Add(const EpisodeResult& r) { episodes_.push_back(r); }
  const std::vector<EpisodeResult>& episodes() const { return episodes_; }
  const AggregateConfig& config() const { return cfg_; }
  AggregateResult Compute() const;

 private:
  AggregateConfig cfg_;
  std::vector<EpisodeResult> episodes_;
};

// Paired class gaps of an encounter set (docs/evaluation.md, "Semantic
// margins"): the episodes are grouped by seed (one geometry, several
// classes); in each group every class gets the mean of its minimum distances
// over the group's complete episodes, and the gap of classes (a, b) is
// mean_a − mean_b, for each pair once with a the later class (d_elder −
// d_adult). Estimated over the groups holding both, with the t interval: the geometry cancels, what
// is left is how differently the planner treats the two classes.
struct PairedGap {
  std::string a, b;  // class names: gap = d_a − d_b
  Estimate gap_m;
};
std::vector<PairedGap> PairedClassGaps(const std::vector<EpisodeResult>& episodes);
// A Markdown table of the gaps of several labelled runs.
std::string PairedGapsMarkdown(
    const std::vector<std::pair<std::string, std::vector<PairedGap>>>& runs);

// The class-shuffle ablation, paired (docs/evaluation.md, "Semantic
// margins"): the same seeds played with the true classes and with the
// classes permuted. Per seed, the gap d_a − d_b of each view as in
// PairedClassGaps; the effect is the true gap minus the shuffled one, over
// the seeds holding both classes in both views, with the t interval. What
// the geometry makes (a smaller body, more adults than elders in a crowd)
// is in both views and cancels: the effect is what the classes themselves
// change.
struct ShuffleEffect {
  std::string a, b;     // class names: gap = d_a − d_b
  Estimate truth_m;     // the gap with the true classes, over the paired seeds
  Estimate shuffled_m;  // the gap with the classes shuffled, same seeds
  Estimate effect_m;    // truth − shuffled, paired per seed
};
std::vector<ShuffleEffect> PairedShuffleEffects(const std::vector<EpisodeResult>& truth,
                                                const std::vector<EpisodeResult>& shuffled);
// A Markdown table of the effects of several labelled runs, with the share of
// the true gap the shuffle removes.
std::string ShuffleEffectsMarkdown(
    const std::vector<std::pair<std::string, std::vector<ShuffleEffect>>>& runs);

// SPEC §9's semantics criterion on a symmetric set: the same seeds played
// by the planner with the true classes, by a class-blind baseline (raw), and
// optionally by the planner with the classes shuffled. Per class pair,
// paired over the seeds holding both classes in every view: G (the
// planner's gap d_a − d_b), G_baseline, the excess G − G_baseline with its t
// interval, G_shuffled, and the share of the excess that the shuffle
// removes, (G − G_shuffled) ÷ (G − G_baseline) (NaN when the excess is
// below kMinExcessForShareM or no shuffled view is given: a share of an
// excess of a few millimetres says nothing).
constexpr double kMinExcessForShareM = 0.05;
struct SemanticExcess {
  std::string a, b;  // class names: gap = d_a − d_b
  Estimate truth_m, baseline_m, excess_m;
  Estimate shuffled_m, removed_m;  // n = 0 without a shuffled view
  double removed_share = std::numeric_limits<double>::quiet_NaN();
};
std::vector<SemanticExcess> PairedSemanticExcess(const std::vector<EpisodeResult>& truth,
                                                 const std::vector<EpisodeResult>& shuffled,
                                                 const std::vector<EpisodeResult>& baseline);
std::string SemanticExcessMarkdown(
    const std::vector<std::pair<std::string, std::vector<SemanticExcess>>>& runs);

}  // namespace eval
}  // namespace navsafe
