#include "navsafe/idl/shm_lockstep.h"

#include <algorithm>
#include <cstring>
#include <string>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace shm {

namespace {

namespace fcdr = eprosima::fastcdr;

size_t MaxHeaderBytes() { return msg::StepHeader::getMaxCdrSerializedSize(0); }

}  // namespace

uint32_t ObsSlotBytes(int rows, int obs_dim) {
  const size_t row = MaxHeaderBytes() + 8 + sizeof(float) * size_t(obs_dim);
  return uint32_t(sizeof(ObsMsgHeader) + size_t(std::max(rows, 1)) * row + 8);
}

uint32_t ActSlotBytes(int entries) {
  return uint32_t(sizeof(ActMsgHeader) + size_t(std::max(entries, 1)) * sizeof(ActEntry));
}

ObsWriter::ObsWriter(Segment* seg, uint32_t obs_dim) : seg_(seg), obs_dim_(obs_dim) {
  const size_t cap = seg->slot_bytes(Dir::kDown);
  const size_t row_bound = MaxHeaderBytes() + 8 + sizeof(float) * obs_dim;
  if (cap > sizeof(ObsMsgHeader) + 8) per_msg_ = int((cap - sizeof(ObsMsgHeader) - 8) / row_bound);
  headers_.reserve(size_t(std::max(per_msg_, 0)));
}

float* ObsWriter::AddRow(const msg::StepHeader& h) {
  if (per_msg_ <= 0) return nullptr;
  if (open_ != nullptr && int(headers_.size()) == per_msg_) Flush();
  if (open_ == nullptr) {
    open_ = seg_->BeginWrite(Dir::kDown);
    if (open_ == nullptr) return nullptr;
  }
  float* row = reinterpret_cast<float*>(open_ + sizeof(ObsMsgHeader)) + headers_.size() * obs_dim_;
  headers_.push_back(h);
  return row;
}

void ObsWriter::Flush() {
  if (open_ == nullptr) return;
  const size_t cap = seg_->slot_bytes(Dir::kDown);
  const size_t cdr_off = sizeof(ObsMsgHeader) + sizeof(float) * obs_dim_ * headers_.size();
  fcdr::FastBuffer fb(reinterpret_cast<char*>(open_ + cdr_off), cap - cdr_off);
  fcdr::Cdr cdr(fb, fcdr::Cdr::DEFAULT_ENDIAN, fcdr::Cdr::CORBA_CDR);
  for (const msg::StepHeader& h : headers_) h.serialize(cdr);
  ObsMsgHeader mh{};
  mh.epoch = seg_->epoch();
  mh.server_instance = seg_->spec().server_instance;
  mh.batch_seq = ++seq_;
  mh.obs_dim = obs_dim_;
  mh.rows = uint32_t(headers_.size());
  mh.cdr_bytes = uint32_t(cdr.getSerializedDataLength());
  std::memcpy(open_, &mh, sizeof(mh));
  seg_->CommitWrite(Dir::kDown, uint32_t(cdr_off + mh.cdr_bytes));
  open_ = nullptr;
  headers_.clear();
}

Status ParseObsMsg(const uint8_t* p, uint32_t bytes, ObsMsgHeader* h,
                   std::vector<msg::StepHeader>* headers, const float** obs) {
  if (bytes < sizeof(ObsMsgHeader)) {
    return Status::InvalidArgument("observation message of " + std::to_string(bytes) +
                                   " bytes is shorter than its header");
  }
  std::memcpy(h, p, sizeof(*h));
  const uint64_t cdr_off = sizeof(ObsMsgHeader) + uint64_t(sizeof(float)) * h->obs_dim * h->rows;
  if (h->obs_dim == 0 || h->obs_dim > msg::BOUND_OBS_DIM || h->rows > msg::BOUND_BATCH_ROWS ||
      cdr_off + h->cdr_bytes != bytes) {
    return Status::InvalidArgument("observation message: " + std::to_string(h->rows) + " rows of " +
                                   std::to_string(h->obs_dim) + " floats and " +
                                   std::to_string(h->cdr_bytes) + " header bytes do not fill its " +
                                   std::to_string(bytes) + " bytes");
  }
  headers->resize(h->rows);
  try {
    fcdr::FastBuffer fb(const_cast<char*>(reinterpret_cast<const char*>(p + cdr_off)),
                        h->cdr_bytes);
    fcdr::Cdr cdr(fb, fcdr::Cdr::DEFAULT_ENDIAN, fcdr::Cdr::CORBA_CDR);
    for (auto& sh : *headers) sh.deserialize(cdr);
  } catch (const fcdr::exception::Exception& e) {
    return Status::InvalidArgument(std::string("observation message: bad step header (") +
                                   e.what() + ")");
  }
  *obs = reinterpret_cast<const float*>(p + sizeof(ObsMsgHeader));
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
