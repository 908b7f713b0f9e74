// The evaluator's files: per-episode CSV, aggregate JSON (read back by
// compare and report), persisted episode lines (JSON lines, for resuming),
// and the Markdown table in Table I's layout with the paper's numbers beside
// ours. Pure functions over values; thread-safe.
#pragma once

#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/json.h"

namespace navsafe {
namespace eval {

// One row of the paper's Table I (SPEC §8).
struct PaperRow {
  std::string planner;  // "raw DRL", "SZDRL", "DZDRL"
  std::string variant;  // raw | sz | dz
  double time_s, path_m, collision_pct, success_pct;
  double d[3];  // adult, child, elder [m]
  double d_avg;
  double t[3];  // [s]
  double t_avg;
};
const std::vector<PaperRow>& PaperTableOne();

// Per-episode CSV: one row per episode, class columns by name (the union
// over the episodes, in order of appearance). Empty cells = not applicable.
std::string EpisodesCsv(const std::vector<EpisodeResult>& episodes);

// Aggregate JSON ("format": "navsafe-eval-result/1").
std::string AggregateJson(const AggregateResult& a);
// Reads what AggregateJson wrote (missing fields stay default; a wrong
// format tag or a non-object is an error naming `source`).
Status AggregateFromJson(const JsonValue& j, const std::string& source, AggregateResult* out);
Status LoadAggregateJson(const std::string& path, AggregateResult* out);

// One EpisodeResult per line (the persisted records a restarted evaluator
// resumes from).
std::string EpisodeJsonLine(const EpisodeResult& r);
Status EpisodeFromJson(const JsonValue& j, EpisodeResult* out);
// Reads a JSON-lines file of episodes. A truncated or malformed line (a
// crash mid-write) is skipped and counted in *bad_lines, never fatal.
// A missing file gives an empty list and Ok.
Status LoadEpisodeLines(const std::string& path, std::vector<EpisodeResult>* out,
                        int64_t* bad_lines);

// Markdown: Table I's layout (the paper's row of each variant directly above
// ours), then the intervals, the per-class zone-time conventions and the
// integrity counters. `with_paper` = false leaves the paper's rows out.
std::string TableOneMarkdown(const std::vector<AggregateResult>& results, bool with_paper = true);

// One line saying a crowd set's straight-to-goal floor from that planner's
// result on the same seeds: "Straight-to-goal floor (SET, N episodes):
// success S % [lo, hi], collision C %, timeout T %".
std::string FloorLine(const AggregateResult& straight);

// Whole-file helpers. Errors name the path. WriteTextFile replaces `path`
// atomically (WriteFileAtomic): on any error the old file, if any, is left
// as it was and no partial file is left behind.
Status WriteTextFile(const std::string& path, const std::string& text);
Status AppendTextFile(const std::string& path, const std::string& text);
Status ReadTextFile(const std::string& path, std::string* text);

}  // namespace eval
}  // namespace navsafe
