// Episode records: per-step ground truth as a length-delimited protobuf
// stream of navsafe.record.RecordEntry (header, steps, footer per episode).
// RecordWriter appends and flushes per episode so a crash keeps every
// finished episode; RecordReader stops cleanly at a truncated tail.
// Neither is thread-safe.
#pragma once

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/env.h"
#include "navsafe/common/status.h"
#include "navsafe/record.pb.h"

namespace navsafe {

// One whole episode read back.
struct EpisodeRecord {
  record::EpisodeHeader header;
  std::vector<record::StepRecord> steps;
  record::EpisodeFooter footer;
  bool complete = false;  // footer seen
};

class RecordWriter {
 public:
  Status Open(const std::string& path, bool append = false);
  // Header from the env's freshly reset state.
  Status BeginEpisode(const Env& env);
  // One step: the env's state after Step() and its info.
  Status AddStep(const Env& env, const StepInfo& info);
  Status EndEpisode(Outcome outcome, int32_t steps, double path_length_m);
  Status Close();

 private:
  Status Write(const record::RecordEntry& e);
  std::ofstream out_;
};

// Reads every episode of a record file. A truncated last entry is reported
// in `truncated` (not an error): everything before it is returned.
Status ReadRecords(const std::string& path, std::vector<EpisodeRecord>* out,
                   bool* truncated = nullptr);

// The per-step ground truth of an env as a StepRecord.
record::StepRecord MakeStepRecord(const Env& env, const StepInfo* info);

}  // namespace navsafe
