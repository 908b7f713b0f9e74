#include "navsafe/idl/shm_lockstep.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace shm {

void PackRowHeader(const msg::StepHeader& h, RowHeader* r) {
  r->episode_id = h.episode_id();
  r->state_hash = h.state_hash();
  r->sim_time_s = h.sim_time_s();
  const msg::RewardTerms& t = h.reward();
  r->reward[0] = t.arrival();
  r->reward[1] = t.collision();
  r->reward[2] = t.progress();
  r->reward[3] = t.static_zone();
  r->reward[4] = t.dynamic_zone();
  r->reward[5] = t.near_obstacle();
  r->reward[6] = t.total();
  r->applied_v_mps = h.applied_v_mps();
  r->applied_w_radps = h.applied_w_radps();
  const msg::RobotState& rs = h.robot();
  r->robot[0] = rs.x_m();
  r->robot[1] = rs.y_m();
  r->robot[2] = rs.theta_rad();
  r->robot[3] = rs.v_mps();
  r->robot[4] = rs.w_radps();
  r->goal_x_m = h.goal_x_m();
  r->goal_y_m = h.goal_y_m();
  r->env_id = h.env_id();
  r->step = h.step();
  r->action_step = h.action_step();
  r->num_humans_observed = h.num_humans_observed();
  r->outcome = uint32_t(h.outcome());
  r->action_source = uint32_t(h.action_source());
  r->min_scan_m = h.min_scan_m();
  r->done = h.done() ? 1 : 0;
  r->truncated = h.truncated() ? 1 : 0;
  r->action_clamped = h.action_clamped() ? 1 : 0;
  r->action_rejected = h.action_rejected() ? 1 : 0;
}

Status UnpackRowHeader(const RowHeader& r, msg::StepHeader* h) {
  if (r.outcome > uint32_t(msg::OUTCOME_ABORTED) ||
      r.action_source > uint32_t(msg::ACTION_LATEST) ||
      (r.done | r.truncated | r.action_clamped | r.action_rejected) > 1) {
    return Status::InvalidArgument("observation row of env " + std::to_string(r.env_id) +
                                   ": outcome " + std::to_string(r.outcome) + ", action source " +
                                   std::to_string(r.action_source) + " or a flag is out of range");
  }
  h->episode_id(r.episode_id);
  h->state_hash(r.state_hash);
  h->sim_time_s(r.sim_time_s);
  msg::RewardTerms& t = h->reward();
  t.arrival(r.reward[0]);
  t.collision(r.reward[1]);
  t.progress(r.reward[2]);
  t.static_zone(r.reward[3]);
  t.dynamic_zone(r.reward[4]);
  t.near_obstacle(r.reward[5]);
  t.total(r.reward[6]);
  h->applied_v_mps(r.applied_v_mps);
  h->applied_w_radps(r.applied_w_radps);
  msg::RobotState& rs = h->robot();
  rs.x_m(r.robot[0]);
  rs.y_m(r.robot[1]);
  rs.theta_rad(r.robot[2]);
  rs.v_mps(r.robot[3]);
  rs.w_radps(r.robot[4]);
  h->goal_x_m(r.goal_x_m);
  h->goal_y_m(r.goal_y_m);
  h->env_id(r.env_id);
  h->step(r.step);
  h->action_step(r.action_step);
  h->num_humans_observed(r.num_humans_observed);
  h->outcome(msg::Outcome(r.outcome));
  h->action_source(msg::ActionSource(r.action_source));
  h->min_scan_m(r.min_scan_m);
  h->done(r.done != 0);
  h->truncated(r.truncated != 0);
  h->action_clamped(r.action_clamped != 0);
  h->action_rejected(r.action_rejected != 0);
  return Status::Ok();
}

uint32_t RowBytes(uint32_t obs_dim) {
  return uint32_t(sizeof(RowHeader) + ((sizeof(float) * size_t(obs_dim) + 7) & ~size_t(7)));
}

uint32_t ObsSlotBytes(int rows, int obs_dim) {
  return uint32_t(sizeof(ObsMsgHeader) + size_t(std::max(rows, 1)) * RowBytes(uint32_t(obs_dim)));
}

uint32_t ActSlotBytes(int entries) {
  return uint32_t(sizeof(ActMsgHeader) + size_t(std::max(entries, 1)) * sizeof(ActEntry));
}

ObsWriter::ObsWriter(Segment* seg, uint32_t obs_dim)
    : seg_(seg), obs_dim_(obs_dim), row_bytes_(RowBytes(obs_dim)) {
  const size_t cap = seg->slot_bytes(Dir::kDown);
  if (cap > sizeof(ObsMsgHeader)) per_msg_ = int((cap - sizeof(ObsMsgHeader)) / row_bytes_);
}

float* ObsWriter::AddRow(const msg::StepHeader& h) {
  if (per_msg_ <= 0) return nullptr;
  if (open_ != nullptr && rows_ == per_msg_) Flush();
  if (open_ == nullptr) {
    open_ = seg_->BeginWrite(Dir::kDown);
    if (open_ == nullptr) return nullptr;
  }
  uint8_t* row = open_ + sizeof(ObsMsgHeader) + size_t(rows_) * row_bytes_;
  PackRowHeader(h, reinterpret_cast<RowHeader*>(row));
  ++rows_;
  return reinterpret_cast<float*>(row + sizeof(RowHeader));
}

void ObsWriter::Flush() {
  if (open_ == nullptr) return;
  ObsMsgHeader mh{};
  mh.epoch = seg_->epoch();
  mh.server_instance = seg_->spec().server_instance;
  mh.batch_seq = ++seq_;
  mh.obs_dim = obs_dim_;
  mh.rows = uint32_t(rows_);
  mh.row_bytes = row_bytes_;
  std::memcpy(open_, &mh, sizeof(mh));
  seg_->CommitWrite(Dir::kDown, uint32_t(sizeof(ObsMsgHeader) + size_t(rows_) * row_bytes_));
  open_ = nullptr;
  rows_ = 0;
}

Status ParseObsMsg(const uint8_t* p, uint32_t bytes, ObsMsgHeader* h) {
  if (bytes < sizeof(ObsMsgHeader)) {
    return Status::InvalidArgument("observation message of " + std::to_string(bytes) +
                                   " bytes is shorter than its header");
  }
  std::memcpy(h, p, sizeof(*h));
  if (h->obs_dim == 0 || h->obs_dim > msg::BOUND_OBS_DIM || h->rows > msg::BOUND_BATCH_ROWS ||
      h->row_bytes != RowBytes(h->obs_dim) ||
      sizeof(ObsMsgHeader) + uint64_t(h->rows) * h->row_bytes != bytes) {
    return Status::InvalidArgument("observation message: " + std::to_string(h->rows) + " rows of " +
                                   std::to_string(h->row_bytes) + " bytes (" +
                                   std::to_string(h->obs_dim) + " floats) do not fill its " +
                                   std::to_string(bytes) + " bytes");
  }
  return Status::Ok();
}

int WriteActions(Segment* seg, uint64_t epoch, uint64_t batch_seq, const ActEntry* entries,
                 int count) {
  const size_t cap = seg->slot_bytes(Dir::kUp);
  if (cap < sizeof(ActMsgHeader) + sizeof(ActEntry)) return 0;
  const int per_msg = int((cap - sizeof(ActMsgHeader)) / sizeof(ActEntry));
  int done = 0;
  while (done < count) {
    uint8_t* p = seg->BeginWrite(Dir::kUp);
    if (p == nullptr) return done;
    const int n = std::min(per_msg, count - done);
    ActMsgHeader h{};
    h.epoch = epoch;
    h.batch_seq = batch_seq;
    h.sent_ns = dds::MonotonicNs();
    h.count = uint32_t(n);
    std::memcpy(p, &h, sizeof(h));
    std::memcpy(p + sizeof(h), entries + done, sizeof(ActEntry) * size_t(n));
    seg->CommitWrite(Dir::kUp, uint32_t(sizeof(h) + sizeof(ActEntry) * size_t(n)));
    done += n;
  }
  return done;
}

Status ParseActMsg(const uint8_t* p, uint32_t bytes, ActMsgHeader* h, const ActEntry** entries) {
  if (bytes < sizeof(ActMsgHeader)) {
    return Status::InvalidArgument("action message of " + std::to_string(bytes) +
                                   " bytes is shorter than its header");
  }
  std::memcpy(h, p, sizeof(*h));
  if (h->count > msg::BOUND_ENVS || sizeof(ActMsgHeader) + sizeof(ActEntry) * h->count != bytes) {
    return Status::InvalidArgument("action message: " + std::to_string(h->count) +
                                   " entries do not fill its " + std::to_string(bytes) + " bytes");
  }
  *entries = reinterpret_cast<const ActEntry*>(p + sizeof(ActMsgHeader));
  return Status::Ok();
}

}  // namespace shm
}  // namespace navsafe
