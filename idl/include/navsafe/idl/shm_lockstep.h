// The lockstep messages of the shared-memory channel (shm_channel.h):
// observation batches down, action batches up. docs/protocol.md
// ("Shared-memory lockstep") has the byte layout.
//
// Down message: ObsMsgHeader; rows × obs_dim floats; then `rows`
// StepHeaders, CDR-serialised one after another (cdr_bytes in all, the DDS
// encoding of the type without its encapsulation). The floats come first so
// that a server writes each row straight into the ring as it is produced.
// Up message: ActMsgHeader, then `count` ActEntry records.
//
// Thread-safety: the functions are stateless; an ObsWriter belongs to the
// ring's one producer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/idl/shm_channel.h"
#include "navsafe/msg/protocol.h"

namespace navsafe {
namespace shm {

struct ObsMsgHeader {
  uint64_t epoch;
  uint64_t server_instance;
  uint64_t batch_seq;
  uint32_t obs_dim;
  uint32_t rows;
  uint32_t cdr_bytes;
  uint32_t reserved;
};

struct ActMsgHeader {
  uint64_t epoch;
  uint64_t batch_seq;
  int64_t sent_ns;  // CLOCK_MONOTONIC when written: the server's measure of the answer time
  uint32_t count;
  uint32_t reserved;
};

struct ActEntry {
  uint32_t env_id;
  uint32_t step;
  uint64_t episode_id;
  double v_mps;
  double w_radps;
};

// Slot sizes that hold `rows` observation rows / `entries` actions.
uint32_t ObsSlotBytes(int rows, int obs_dim);
uint32_t ActSlotBytes(int entries);

// Builds down messages row by row in the ring itself: AddRow returns where
// a row's floats go (in the open message, started on demand), Flush
// publishes the open message. Messages carry the segment's epoch and
// server instance. A message holds up to rows_per_message rows;
// AddRow flushes a full one first. nullptr: the ring is full (the caller
// sends that row another way).
class ObsWriter {
 public:
  ObsWriter(Segment* seg, uint32_t obs_dim);
  float* AddRow(const msg::StepHeader& h);
  void Flush();
  int rows_per_message() const { return per_msg_; }

 private:
  Segment* seg_;
  uint32_t obs_dim_;
  int per_msg_ = 0;
  uint8_t* open_ = nullptr;  // payload of the open message
  uint64_t seq_ = 0;
  std::vector<msg::StepHeader> headers_;
};

// Parses one down message of `bytes` bytes: fills *h and *headers, and
// points *obs at the rows' floats inside the message. An error names what
// is wrong (the message is then to be dropped and counted).
Status ParseObsMsg(const uint8_t* p, uint32_t bytes, ObsMsgHeader* h,
                   std::vector<msg::StepHeader>* headers, const float** obs);

// Writes entries [0, count) as one or more up messages. Returns how many
// were written: less than count when the ring filled up (the caller sends
// the rest another way).
int WriteActions(Segment* seg, uint64_t epoch, uint64_t batch_seq, const ActEntry* entries,
                 int count);

// Parses one up message.
Status ParseActMsg(const uint8_t* p, uint32_t bytes, ActMsgHeader* h, const ActEntry** entries);

}  // namespace shm
}  // namespace navsafe
