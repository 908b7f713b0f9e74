// The in-process results benchmark (navsafe-bench-policy, and navsafe's
// Python evaluate()): plays the SPEC §8 benchmark set (or scenario files, the
// encounter and gap sets) from the evaluation seed stream with any batch
// policy and judges every episode with the evaluator's metrics.
//
// The policy is a callback from a batch of observations to actions, so the
// same loop serves the C++ Policy and a Python callable; for a given policy
// the episodes, their order and their batches are the same whoever calls.
//
// Not thread-safe: one caller; the policy is called on the calling thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/model.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/recorder.h"

namespace navsafe {
namespace eval {

// Actions for `n` observations (rows of `obs_dim` floats, row-major) into
// actions[0..n). A non-ok Status stops the run and is returned by it.
using BatchPolicy = std::function<Status(const float* obs, int n, int obs_dim, Action* actions)>;

struct BenchRunOptions {
  // Episodes of the benchmark set (ignored with scenario files: one each).
  int episodes = 500;
  // A named set (BenchmarkSetByName: paper, hard, crossing, dense, the crowd
  // suite's families) or a paired one: encounter | gap | trio
  // (docs/evaluation.md, docs/scenarios.md).
  std::string set = "paper";
  // Base seed of the evaluation seed stream.
  uint64_t seed = 1;
  // Scenario files played once each instead of the set (none: the set).
  std::vector<std::string> scenarios;
  // The paper, hard, crossing, dense or circle set with this many people
  // (-1: the set's).
  int humans = -1;
  // Drive with the straight-to-goal planner (StraightToGoalAction) instead
  // of `policy`, which is then not called (the crowd sets' floor).
  bool straight_to_goal = false;
  // Rate and ETA on stderr, prefixed so (empty: no progress lines): one
  // rewritten line on a terminal, a line every 10 % or 10 s otherwise.
  std::string progress_prefix;
  // Envs stepped per policy batch (the batch holds the envs still playing).
  int num_envs = 16;
  // A record of every episode (empty: none); records with one env.
  std::string records;
  // Its format: by the file name (".mcap": MCAP for Foxglove), or forced.
  RecordFormat records_format = RecordFormat::kAuto;
  // The aggregate's label (tables, plots) and variant (raw | sz | dz: its
  // own zone and the paper's row beside it).
  std::string label;
  std::string variant = "raw";
};

// What a run produced.
struct BenchRun {
  Aggregator agg;
  bool encounter = false;  // a paired set (encounter, gap or trio)
};

// Plays every episode of the set in `model` (evaluation mode: the eval goal
// radius) with `policy` and judges it into out->agg.
Status PlayBenchmark(std::shared_ptr<const Model> model, const BenchRunOptions& opt,
                     const BatchPolicy& policy, BenchRun* out);

// The paired-gap section of a table (encounter and gap sets).
std::string PairedGapsSection(const Aggregator& agg);
// table1.md of one run: Table I beside the paper's row, and the paired
// class gaps of a paired set.
std::string BenchTableMarkdown(const BenchRun& run, const AggregateResult& res);
// Writes result.json, episodes.csv and table1.md (`table`) to `dir`,
// creating it.
Status WriteBenchFiles(const std::string& dir, const Aggregator& agg, const AggregateResult& res,
                       const std::string& table);

}  // namespace eval
}  // namespace navsafe
