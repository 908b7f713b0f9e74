#include "navsafe/common/record.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/util/delimited_message_util.h>

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <cstring>

namespace navsafe {

record::StepRecord MakeStepRecord(const Env& env, const StepInfo* info) {
  const WorldState& s = env.state();
  record::StepRecord r;
  r.set_step(s.step);
  r.set_robot_x(static_cast<float>(s.robot.pos.x));
  r.set_robot_y(static_cast<float>(s.robot.pos.y));
  r.set_robot_theta(static_cast<float>(s.robot.theta_rad));
  r.set_robot_v(static_cast<float>(s.robot.v_mps));
  r.set_robot_w(static_cast<float>(s.robot.w_radps));
  const auto& derived = env.derived();
  for (size_t i = 0; i < s.humans.size(); ++i) {
    const Human& h = s.humans[i];
    auto* hr = r.add_humans();
    hr->set_class_id(env.model().classes[h.class_index].id);
    hr->set_x(static_cast<float>(h.pos.x));
    hr->set_y(static_cast<float>(h.pos.y));
    hr->set_vx(static_cast<float>(h.vel.x));
    hr->set_vy(static_cast<float>(h.vel.y));
    hr->set_radius(static_cast<float>(h.radius_m));
    hr->set_in_static_zone(derived[i].in_static);
    hr->set_in_dynamic_zone(derived[i].in_dynamic);
  }
  if (info) {
    r.set_reward(static_cast<float>(info->reward.total));
    r.set_min_scan(static_cast<float>(info->min_scan_m));
    r.set_geometric_contact(info->geometric_contact);
  }
  return r;
}

namespace {

uint32_t Crc32(const std::string& b) {
  return static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(b.size())));
}

void PutVarint(uint32_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

}  // namespace

Status RecordWriter::Open(const std::string& path, bool append) {
  path_ = path;
  version_ = 2;
  bool fresh = true;
  if (append) {
    // Continue an existing file in its own version.
    std::ifstream in(path, std::ios::binary);
    char first = 0;
    if (in && in.get(first)) {
      fresh = false;
      version_ = first == '\0' ? 2 : 1;
    }
  }
  out_.open(path, std::ios::binary | (append ? std::ios::app : std::ios::trunc));
  if (!out_) return Status::IoError(path + ": cannot open record file for writing");
  if (fresh) out_.write(kRecordMagicV2, sizeof(kRecordMagicV2));
  if (!out_) return Status::IoError(path + ": record write failed");
  return Status::Ok();
}

Status RecordWriter::Write(const record::RecordEntry& e) {
  if (!out_.is_open()) return Status::IoError(path_ + ": record file is not open");
  if (version_ == 1) {
    if (!google::protobuf::util::SerializeDelimitedToOstream(e, &out_)) {
      return Status::IoError(path_ + ": record write failed");
    }
    return Status::Ok();
  }
  buf_.clear();
  if (!e.SerializeToString(&buf_)) return Status::Internal(path_ + ": record entry too large");
  std::string head;
  PutVarint(static_cast<uint32_t>(buf_.size()), &head);
  const uint32_t crc = Crc32(buf_);
  char tail[4] = {char(crc & 0xff), char((crc >> 8) & 0xff), char((crc >> 16) & 0xff),
                  char((crc >> 24) & 0xff)};
  out_.write(head.data(), std::streamsize(head.size()));
  out_.write(buf_.data(), std::streamsize(buf_.size()));
  out_.write(tail, 4);
  if (!out_) return Status::IoError(path_ + ": record write failed (disk full?)");
  return Status::Ok();
}

Status RecordWriter::BeginEpisode(const Env& env) {
  record::RecordEntry e;
  auto* h = e.mutable_header();
  h->set_seed(env.state().seed);
  h->set_episode_id(env.state().episode_id);
  h->set_scenario(env.scenario().name);
  h->set_goal_x(static_cast<float>(env.state().goal.x));
  h->set_goal_y(static_cast<float>(env.state().goal.y));
  h->set_dt(static_cast<float>(env.model().cfg.world().dt_s()));
  h->set_robot_radius(static_cast<float>(env.model().cfg.robot().radius_m()));
  for (const auto& c : env.model().classes) h->add_class_names(c.name);
  NAVSAFE_RETURN_IF_ERROR(Write(e));
  record::RecordEntry s;
  *s.mutable_step() = MakeStepRecord(env, nullptr);
  return Write(s);
}

Status RecordWriter::AddStep(const Env& env, const StepInfo& info) {
  record::RecordEntry e;
  *e.mutable_step() = MakeStepRecord(env, &info);
  return Write(e);
}

Status RecordWriter::EndEpisode(Outcome outcome, int32_t steps, double path_length_m) {
  record::RecordEntry e;
  e.mutable_footer()->set_outcome(static_cast<int32_t>(outcome));
  e.mutable_footer()->set_steps(steps);
  e.mutable_footer()->set_path_length(static_cast<float>(path_length_m));
  NAVSAFE_RETURN_IF_ERROR(Write(e));
  out_.flush();
  return out_ ? Status::Ok() : Status::IoError(path_ + ": record write failed (disk full?)");
}

Status RecordWriter::Close() {
  if (!out_.is_open()) return Status::Ok();
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok || out_.fail()) return Status::IoError(path_ + ": record write failed (disk full?)");
  return Status::Ok();
}

RecordEntryReader::RecordEntryReader(google::protobuf::io::ZeroCopyInputStream* in,
                                     std::string name)
    : in_(in), name_(std::move(name)) {}

Status RecordEntryReader::Next(record::RecordEntry* e, bool* end, bool* truncated) {
  *end = false;
  *truncated = false;
  if (version_ == 0) {
    // Peek at the first byte: zero starts the version-2 magic.
    const void* data = nullptr;
    int size = 0;
    while (size == 0) {
      if (!in_->Next(&data, &size)) {
        *end = true;  // an empty file
        version_ = 2;
        return Status::Ok();
      }
    }
    const bool v2 = static_cast<const char*>(data)[0] == '\0';
    in_->BackUp(size);
    if (v2) {
      google::protobuf::io::CodedInputStream cis(in_);
      char magic[sizeof(kRecordMagicV2)];
      if (!cis.ReadRaw(magic, sizeof(magic))) {
        *end = *truncated = true;
        version_ = 2;
        return Status::Ok();
      }
      if (std::memcmp(magic, kRecordMagicV2, sizeof(magic)) != 0) {
        return Status::Corrupt(name_ + ": not a navsafe record (bad magic)");
      }
      offset_ = sizeof(magic);
      version_ = 2;
    } else {
      version_ = 1;
    }
  }
  e->Clear();
  if (version_ == 1) {
    // Length-delimited entries. The length is bounded like version 2's: an
    // unbounded one let a 33-byte file make protobuf reserve ~50 MB for a
    // string it declared (found by record_fuzz).
    google::protobuf::io::CodedInputStream cis(in_);
    const int start = cis.CurrentPosition();
    uint32_t len = 0;
    if (!cis.ReadVarint32(&len)) {
      *end = true;
      *truncated = cis.CurrentPosition() != start;
      return Status::Ok();
    }
    if (len > kMaxRecordEntryBytes) {
      return Status::Corrupt(name_ + ": entry " + std::to_string(entries_) + ": length " +
                             std::to_string(len) + " is impossible");
    }
    const auto limit = cis.PushLimit(int(len));
    if (!e->ParseFromCodedStream(&cis) || !cis.ConsumedEntireMessage()) {
      *end = *truncated = true;
      return Status::Ok();
    }
    cis.PopLimit(limit);
    ++entries_;
    return Status::Ok();
  }
  google::protobuf::io::CodedInputStream cis(in_);
  const int start = cis.CurrentPosition();
  uint32_t len = 0;
  if (!cis.ReadVarint32(&len)) {
    *end = true;
    *truncated = cis.CurrentPosition() != start;
    return Status::Ok();
  }
  const std::string where =
      name_ + ": entry " + std::to_string(entries_) + " (byte " + std::to_string(offset_) + ")";
  if (len > kMaxRecordEntryBytes) {
    return Status::Corrupt(where + ": length " + std::to_string(len) + " is impossible");
  }
  uint32_t crc = 0;
  if (!cis.ReadString(&buf_, int(len)) || !cis.ReadLittleEndian32(&crc)) {
    *end = *truncated = true;
    return Status::Ok();
  }
  if (Crc32(buf_) != crc) return Status::Corrupt(where + ": checksum mismatch");
  if (!e->ParseFromString(buf_)) return Status::Corrupt(where + ": entry does not parse");
  offset_ += cis.CurrentPosition() - start;
  ++entries_;
  return Status::Ok();
}

Status ReadRecords(const std::string& path, std::vector<EpisodeRecord>* out, bool* truncated) {
  if (truncated) *truncated = false;
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return Status::NotFound(path + ": cannot open record file");
  google::protobuf::io::FileInputStream raw(fd);
  raw.SetCloseOnDelete(true);
  RecordEntryReader reader(&raw, path);
  out->clear();
  EpisodeRecord cur;
  bool in_episode = false;
  while (true) {
    record::RecordEntry e;
    bool end = false, cut = false;
    Status st = reader.Next(&e, &end, &cut);
    if (!st.ok()) return st;
    if (end) {
      if (cut && truncated) *truncated = true;
      break;
    }
    if (e.has_header()) {
      if (in_episode) out->push_back(std::move(cur));
      cur = EpisodeRecord();
      cur.header = e.header();
      in_episode = true;
    } else if (e.has_step()) {
      if (!in_episode) return Status::Corrupt(path + ": step entry before any header");
      cur.steps.push_back(e.step());
    } else if (e.has_footer()) {
      if (!in_episode) return Status::Corrupt(path + ": footer entry before any header");
      cur.footer = e.footer();
      cur.complete = true;
      out->push_back(std::move(cur));
      cur = EpisodeRecord();
      in_episode = false;
    }
  }
  if (in_episode) out->push_back(std::move(cur));
  return Status::Ok();
}

}  // namespace navsafe
