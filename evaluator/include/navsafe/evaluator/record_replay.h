// Episode records (common/proto/navsafe/record.proto: a length-delimited
// stream of RecordEntry — header, StepRecord..., footer per episode) as an
// evaluator input: converters to the plain samples, a streaming reader that
// never loads a whole file, and a replay that computes EpisodeResults.
// Record conventions (common/src/record.cpp): the first StepRecord after the
// header is the reset state (step 0); HumanState.class_id is the class id,
// taken here as the index into the header's class_names (the shipped class
// tables have id == index).
// Not thread-safe; one caller per reader.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/episode.h"
#include "navsafe/record.pb.h"

namespace navsafe {
namespace eval {

void SampleFromStepRecord(const record::StepRecord& r, WorldSample* out);
EpisodeInfo InfoFromHeader(const record::EpisodeHeader& h);
EpisodeEnd EndFromFooter(const record::EpisodeFooter& f);
// Outcome from the footer's integer; unknown values -> kError.
Outcome OutcomeFromInt(int32_t v);

// Callbacks of the streaming reader; any may be empty.
struct RecordCallbacks {
  std::function<void(const record::EpisodeHeader&)> on_header;
  std::function<void(const record::StepRecord&)> on_step;
  std::function<void(const record::EpisodeFooter&)> on_footer;
};

struct RecordReadStats {
  int64_t entries = 0;
  int64_t orphan_entries = 0;  // a step/footer outside an episode: skipped
  bool truncated = false;      // the stream ended inside an entry
};

// Streams `path` entry by entry. A missing file is NotFound; a truncated
// tail is not an error (stats->truncated).
Status ReadRecordFile(const std::string& path, const RecordCallbacks& cb, RecordReadStats* stats);
// Same over an in-memory buffer (benchmarks, tests).
Status ReadRecordBuffer(const std::string& bytes, const RecordCallbacks& cb,
                        RecordReadStats* stats);

// What the replay adds to what the records carry.
struct ReplayOptions {
  std::string source;  // EpisodeKey::server of the episodes (default: the path)
  MetricsConfig metrics;
  // Optional own-zone check and static geometry (see EpisodeInfo).
  std::vector<double> class_static_zone_m;
  ZoneParams zones;
  std::vector<Segment> walls;
};

struct ReplayStats {
  RecordReadStats read;
  int64_t episodes = 0;
  int64_t samples = 0;      // StepRecords fed
  int64_t rejected = 0;     // dropped: malformed, duplicate, outside an episode
  int64_t bad_headers = 0;  // episodes whose header was invalid (skipped)
};

// Replays a record file (or buffer) through EpisodeAccumulators: one result
// per episode. An episode without footer (the writer died) is incomplete.
Status ReplayRecordFile(const std::string& path, const ReplayOptions& opt,
                        std::vector<EpisodeResult>* out, ReplayStats* stats);
Status ReplayRecordBuffer(const std::string& bytes, const ReplayOptions& opt,
                          std::vector<EpisodeResult>* out, ReplayStats* stats);

}  // namespace eval
}  // namespace navsafe
