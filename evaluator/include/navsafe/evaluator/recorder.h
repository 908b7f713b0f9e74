// Opens an episode recorder by format: navsafe's .navrec stream
// (navsafe/common/record.h: ground truth per step, read back by
// navsafe-eval replay and the viewer) or MCAP (navsafe/evaluator/
// mcap_recorder.h: opens in Foxglove). Used by navsafe-sim --record,
// navsafe-bench-policy --records and navsafe.evaluate(records=...).
#pragma once

#include <memory>
#include <string>

#include "navsafe/common/record.h"
#include "navsafe/common/status.h"

namespace navsafe {

enum class RecordFormat {
  kAuto,    // by the file name: ".mcap" is MCAP, anything else .navrec
  kNavrec,  // navsafe's record stream
  kMcap,    // MCAP with ROS 2 messages
};

// "auto" | "navrec" | "mcap" -> *format; InvalidArgument naming the value.
Status ParseRecordFormat(const std::string& name, RecordFormat* format);
// The format a file gets: `format`, or for kAuto the one its name implies.
RecordFormat ResolveRecordFormat(const std::string& path, RecordFormat format);

// Opens `path` for writing episodes in `format` into *out.
Status OpenEpisodeRecorder(const std::string& path, RecordFormat format,
                           std::unique_ptr<EpisodeRecorder>* out);

}  // namespace navsafe
