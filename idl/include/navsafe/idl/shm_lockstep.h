// The lockstep messages of the shared-memory channel (shm_channel.h):
// observation batches down, action batches up. docs/protocol.md
// ("Shared-memory lockstep") has the byte layout.
//
// Down message: ObsMsgHeader, then `rows` rows of row_bytes each: a RowHeader
// (the StepHeader in a fixed layout), then obs_dim floats, padded to 8
// bytes. A server writes each row straight into the ring as it is
// produced. Fixed fields, not CDR: encoding and decoding StepHeaders was a
// tenth of a 16-env round's server time.
// Up message: ActMsgHeader, then `count` ActEntry records.
//
// Thread-safety: the functions are stateless; an ObsWriter belongs to the
// ring's one producer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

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
  uint32_t row_bytes;  // RowBytes(obs_dim)
  uint32_t reserved;
};

// msg::StepHeader, field for field (the IDL's comments say what they mean),
// enums as u32, booleans as u8 0/1.
struct RowHeader {
  uint64_t episode_id;
  uint64_t state_hash;
  double sim_time_s;
  // arrival, collision, progress, static_zone, dynamic_zone, near_obstacle, total
  double reward[7];
  double applied_v_mps;
  double applied_w_radps;
  double robot[5];  // x_m, y_m, theta_rad, v_mps, w_radps
  double goal_x_m;
  double goal_y_m;
  uint32_t env_id;
  uint32_t step;
  uint32_t action_step;
  uint32_t num_humans_observed;
  uint32_t outcome;
  uint32_t action_source;
  float min_scan_m;
  uint8_t done;
  uint8_t truncated;
  uint8_t action_clamped;
  uint8_t action_rejected;
};
static_assert(sizeof(RowHeader) == 184, "RowHeader is part of the wire layout");

// Converts between the two; Unpack refuses enums out of range and booleans
// other than 0 and 1.
void PackRowHeader(const msg::StepHeader& h, RowHeader* r);
Status UnpackRowHeader(const RowHeader& r, msg::StepHeader* h);

// Bytes of one down row (header, floats, padding).
uint32_t RowBytes(uint32_t obs_dim);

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

// Builds down messages row by row in the ring itself: AddRow writes the
// row's header and returns where its floats go (in the open message,
// started on demand), Flush publishes the open message. Messages carry the segment's epoch and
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
  uint32_t row_bytes_;
  int per_msg_ = 0;
  uint8_t* open_ = nullptr;  // payload of the open message
  int rows_ = 0;             // rows in it
  uint64_t seq_ = 0;
};

// Checks one down message of `bytes` bytes and fills *h. An error names what
// is wrong (the message is then to be dropped and counted). Row k of a
// checked message: ObsRow (a copy of its header, to unpack: the writer may
// change the shared bytes under a reader) and ObsRowFloats.
Status ParseObsMsg(const uint8_t* p, uint32_t bytes, ObsMsgHeader* h);
inline RowHeader ObsRow(const uint8_t* p, const ObsMsgHeader& h, uint32_t k) {
  RowHeader r;
  std::memcpy(&r, p + sizeof(ObsMsgHeader) + size_t(k) * h.row_bytes, sizeof(r));
  return r;
}
inline const float* ObsRowFloats(const uint8_t* p, const ObsMsgHeader& h, uint32_t k) {
  return reinterpret_cast<const float*>(p + sizeof(ObsMsgHeader) + size_t(k) * h.row_bytes +
                                        sizeof(RowHeader));
}

// Writes entries [0, count) as one or more up messages. Returns how many
// were written: less than count when the ring filled up (the caller sends
// the rest another way).
int WriteActions(Segment* seg, uint64_t epoch, uint64_t batch_seq, const ActEntry* entries,
                 int count);

// Parses one up message.
Status ParseActMsg(const uint8_t* p, uint32_t bytes, ActMsgHeader* h, const ActEntry** entries);

}  // namespace shm
}  // namespace navsafe
