// The ceiling of the class-shuffle ablation on a set (docs/evaluation.md,
// "How much of the gap can the classes make?"). The ablation's share removed
// is bounded by what the scene leaves to the classes: on a set where a
// robot seldom meets anybody, no margin per class can move the mean minimum
// distances far. This models the most a policy could do there: from one
// policy's successful episodes, a robot that keeps a berth R_L from every
// person it is told is of class L, as far as its start and its goal allow,
// and is otherwise the same. Per episode, a class k told label L gets
//   D_k(L) = min(cap_k, max(d_k, R_L)),
// d_k the episode's minimum distance to the class and cap_k the smaller of
// its distances where the robot started and where it ended (a successful
// robot stood at both). The gap d_hi − d_lo is then read with the true
// labels and under the ablation's three permutation readings.
#pragma once

#include <string>
#include <vector>

#include "navsafe/evaluator/episode.h"

namespace navsafe {
namespace eval {

struct CeilingReading {
  std::vector<double> berth_m;  // per class index (label); +inf = as far as start and goal allow
  double d_hi_m = 0.0;          // mean D of the hi class told its own label
  double d_lo_m = 0.0;
  double truth_m = 0.0;    // d_hi − d_lo, true labels
  double uniform_m = 0.0;  // the gap averaged over every permutation of the labels
  double derange_m = 0.0;  // ... over the permutations that leave no class its own label
  double swap_m = 0.0;     // ... with the hi and lo labels exchanged
  // Share of the true gap each reading removes: (truth − reading) ÷ truth.
  double Removed(double reading_m) const { return (truth_m - reading_m) / truth_m; }
};

struct ShuffleCeiling {
  std::vector<std::string> class_names;  // of the episodes used
  std::string hi, lo;                    // the gap's classes (d_hi − d_lo)
  int64_t episodes = 0;                  // complete successful episodes used
  std::vector<CeilingReading> readings;  // one per berth vector asked for
};

// `berths`: one vector per reading, a berth per class index of the
// episodes' class names. Uses the complete successful episodes whose class
// names are the first such episode's and which hold every class (the
// uniform reading tells hi and lo each label), with their start and end
// distances. An error when there is none, when hi or lo
// is not a class, when a berth vector has the wrong size or a negative or
// NaN berth, or when there are more than 6 classes (720 permutations).
Status ComputeShuffleCeiling(const std::vector<EpisodeResult>& episodes, const std::string& hi,
                             const std::string& lo, const std::vector<std::vector<double>>& berths,
                             ShuffleCeiling* out);

// The berth vectors of the standard table: for each R in `radii_m` (+inf
// allowed), R for hi alone, and R for every class but lo (the classes in
// between get the hi's berth: under the uniform reading lo is told their
// labels too). Deduplicated, in order.
std::vector<std::vector<double>> StandardCeilingBerths(const std::vector<std::string>& class_names,
                                                       const std::string& hi, const std::string& lo,
                                                       const std::vector<double>& radii_m);

std::string ShuffleCeilingMarkdown(const ShuffleCeiling& c);

}  // namespace eval
}  // namespace navsafe
