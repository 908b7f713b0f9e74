// The HTML report: one self-contained page (no external resources) with
// inline SVG plots — Table I beside the paper, trajectories of the
// qualitative scenarios in the style of the paper's Fig. 3 (robot marked
// every 0.5 s, humans every 1.5 s, by class, zones, collision points), the
// exceed-threshold bars per class (Fig. 4, share of runs), per-class
// distributions of the minimum distance, and training curves from the
// agent's JSON-lines log. Pure functions over values; thread-safe.
#pragma once

#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/aggregate.h"

namespace navsafe {
namespace eval {

// One recorded episode as positions per step (for trajectory plots).
struct EpisodeTrack {
  std::string planner;  // label of the planner that drove it
  std::string scenario;
  uint64_t seed = 0;
  double dt_s = 0.1;
  Vec2 goal;
  double robot_radius_m = 0.3;
  std::vector<std::string> class_names;
  std::vector<Vec2> robot;                // per step
  std::vector<int32_t> human_class;       // per human
  std::vector<std::vector<Vec2>> humans;  // per human, per step
  Outcome outcome = Outcome::kRunning;    // kAborted when the footer is missing
};

// Every episode of a record file as tracks labelled `planner`.
Status LoadTracks(const std::string& record_path, const std::string& planner,
                  std::vector<EpisodeTrack>* out);

// One training run's curves from the agent's JSON-lines log. Tolerant: the
// step is read from "step" (else "env_steps", "timesteps"), the mean
// episode return from "mean_return" (what navsafe-agent train writes; else
// "mean_reward"); missing fields are NaN for that point; unparsable lines
// are skipped and counted.
struct TrainingCurve {
  std::string label;
  std::vector<double> step, success_rate, collision_rate, mean_return;
};
Status LoadTrainingLog(const std::string& path, const std::string& label, TrainingCurve* out,
                       int64_t* bad_lines);
// Same from in-memory text.
TrainingCurve ParseTrainingLog(const std::string& text, const std::string& label,
                               int64_t* bad_lines);

struct ReportInput {
  std::string title = "navsafe evaluation report";
  std::string subtitle;                  // free text (profile, sets, commit)
  std::vector<AggregateResult> results;  // one per planner (and set)
  // The straight-to-goal planner's result per set (matched by set name):
  // the floor drawn and listed beside a suite report's sets.
  std::vector<AggregateResult> floors;
  std::vector<EpisodeTrack> tracks;  // qualitative scenarios, any planners
  std::vector<TrainingCurve> curves;
  // Static zone radius per class name for drawing zones [m]; classes not
  // listed get no zone circle.
  std::vector<std::pair<std::string, double>> class_zone_m;
  double threshold_m = 1.5;  // Fig. 4's threshold
};

std::string RenderReport(const ReportInput& in);

// The suite table of a report over several sets: per set and planner the
// rates, the mean minimum distance per class and the set's floor.
std::string SuiteTableMarkdown(const std::vector<AggregateResult>& results,
                               const std::vector<AggregateResult>& floors);

}  // namespace eval
}  // namespace navsafe
