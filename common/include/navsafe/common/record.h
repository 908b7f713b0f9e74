// Episode records (`.navrec`): per-step ground truth as a stream of
// navsafe.record.RecordEntry (header, steps, footer per episode).
// RecordWriter appends and flushes per episode so a crash keeps every
// finished episode; the readers stop cleanly at a truncated tail. None of
// the classes is thread-safe.
//
// Format, version 2 (written since issue 28): the 8 bytes kRecordMagicV2,
// then per entry a varint length, the serialised RecordEntry and its
// CRC-32 (zlib's, 4 bytes little-endian). A flipped bit in an entry is
// reported as corrupt (Status::Corrupt naming the entry and byte offset),
// never read as other numbers. Version 1 (no magic: the first byte is an
// entry's non-zero length; length-delimited entries without checksum) is
// still read, without that check.
#pragma once

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/env.h"
#include "navsafe/common/status.h"
#include "navsafe/record.pb.h"

namespace google {
namespace protobuf {
namespace io {
class ZeroCopyInputStream;
}
}  // namespace protobuf
}  // namespace google

namespace navsafe {

// "\0NAVREC2": a version-1 file never starts with a zero byte.
inline constexpr char kRecordMagicV2[8] = {'\0', 'N', 'A', 'V', 'R', 'E', 'C', '2'};
// An entry longer than this is corrupt (a step with 64 humans is ~3 kB).
inline constexpr uint32_t kMaxRecordEntryBytes = 16u << 20;

// Reads the entries of one record stream, either version.
class RecordEntryReader {
 public:
  // `in` must outlive the reader; `name` names it in errors.
  RecordEntryReader(google::protobuf::io::ZeroCopyInputStream* in, std::string name);
  // The next entry into *e. *end: no more entries (clean end, or a
  // truncated tail: *truncated). Corrupt: a checksum mismatch, an entry
  // that does not parse (version 2) or a bad magic.
  Status Next(record::RecordEntry* e, bool* end, bool* truncated);
  int version() const { return version_; }  // 0 until the first Next()
  int64_t entries() const { return entries_; }

 private:
  google::protobuf::io::ZeroCopyInputStream* in_;
  std::string name_;
  int version_ = 0;
  int64_t entries_ = 0;
  int64_t offset_ = 0;  // of the next entry (version 2)
  std::string buf_;
};

// One whole episode read back.
struct EpisodeRecord {
  record::EpisodeHeader header;
  std::vector<record::StepRecord> steps;
  record::EpisodeFooter footer;
  bool complete = false;  // footer seen
};

// Where played episodes are recorded, whatever the file format: a .navrec
// stream (RecordWriter) or an MCAP file (navsafe/evaluator/recorder.h opens
// either by name). Each call's Status is the first write error; a caller
// that gets one stops and reports it (the episodes finished before it are
// kept, as each format says).
class EpisodeRecorder {
 public:
  virtual ~EpisodeRecorder() = default;
  // Header from the env's freshly reset state.
  virtual Status BeginEpisode(const Env& env) = 0;
  // One step: the env's state after Step() and its info.
  virtual Status AddStep(const Env& env, const StepInfo& info) = 0;
  virtual Status EndEpisode(Outcome outcome, int32_t steps, double path_length_m) = 0;
  // Finishes the file; the error of a failed flush (a full disk) is
  // returned here if no earlier call reported it.
  virtual Status Close() = 0;
};

class RecordWriter : public EpisodeRecorder {
 public:
  Status Open(const std::string& path, bool append = false);
  Status BeginEpisode(const Env& env) override;
  Status AddStep(const Env& env, const StepInfo& info) override;
  // Flushes: a crash after it keeps the episode.
  Status EndEpisode(Outcome outcome, int32_t steps, double path_length_m) override;
  Status Close() override;

 private:
  Status Write(const record::RecordEntry& e);
  std::ofstream out_;
  std::string path_;
  int version_ = 2;  // an appended version-1 file stays version 1
  std::string buf_;
};

// Reads every episode of a record file. A truncated last entry is reported
// in `truncated` (not an error): everything before it is returned. A
// corrupt entry (checksum) is an error; *out then holds the episodes
// before it.
Status ReadRecords(const std::string& path, std::vector<EpisodeRecord>* out,
                   bool* truncated = nullptr);

// The per-step ground truth of an env as a StepRecord.
record::StepRecord MakeStepRecord(const Env& env, const StepInfo* info);

}  // namespace navsafe
