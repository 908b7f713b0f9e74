#include "navsafe/evaluator/record_replay.h"

#include "navsafe/common/mcap.h"
#include "navsafe/common/record.h"

#include <fcntl.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/delimited_message_util.h>
#include <unistd.h>

#include <cmath>
#include <memory>

namespace navsafe {
namespace eval {

namespace gpio = google::protobuf::io;

void SampleFromStepRecord(const record::StepRecord& r, WorldSample* out) {
  out->step = r.has_step() ? r.step() : -1;  // no step: malformed downstream
  out->robot_pos = Vec2(r.robot_x(), r.robot_y());
  out->robot_theta_rad = r.robot_theta();
  out->robot_v_mps = r.robot_v();
  out->robot_w_radps = r.robot_w();
  out->humans.resize(size_t(r.humans_size()));
  for (int i = 0; i < r.humans_size(); ++i) {
    const record::HumanState& h = r.humans(i);
    HumanSample& o = out->humans[size_t(i)];
    o.class_index = h.class_id();
    o.pos = Vec2(h.x(), h.y());
    o.vel = Vec2(h.vx(), h.vy());
    o.radius_m = h.has_radius() ? h.radius() : 0.0;  // missing radius: malformed
    o.in_static = h.in_static_zone();
    o.in_dynamic = h.in_dynamic_zone();
  }
  out->min_scan_m =
      r.has_min_scan() ? double(r.min_scan()) : std::numeric_limits<double>::quiet_NaN();
  out->server_contact = r.has_geometric_contact() ? int8_t(r.geometric_contact()) : int8_t(-1);
}

EpisodeInfo InfoFromHeader(const record::EpisodeHeader& h) {
  EpisodeInfo info;
  info.seed = h.seed();
  info.scenario = h.scenario();
  info.goal = Vec2(h.goal_x(), h.goal_y());
  // Records store floats: 0.1f reads as 0.10000000149. These are config
  // values, so round them back to 7 significant digits.
  auto unfloat = [](float v) {
    if (!std::isfinite(v) || v == 0.0f) return double(v);
    const double scale = std::pow(10.0, 6 - int(std::floor(std::log10(std::fabs(double(v))))));
    return std::round(double(v) * scale) / scale;
  };
  if (h.has_dt()) info.dt_s = unfloat(h.dt());
  if (h.has_robot_radius()) info.robot_radius_m = unfloat(h.robot_radius());
  info.class_names.assign(h.class_names().begin(), h.class_names().end());
  info.first_step = 0;
  return info;
}

Outcome OutcomeFromInt(int32_t v) {
  switch (v) {
    case 0:
      return Outcome::kRunning;
    case 1:
      return Outcome::kSuccess;
    case 2:
      return Outcome::kCollision;
    case 3:
      return Outcome::kTimeout;
    case 4:
      return Outcome::kError;
    case 5:
      return Outcome::kAborted;
    default:
      return Outcome::kError;
  }
}

EpisodeEnd EndFromFooter(const record::EpisodeFooter& f) {
  EpisodeEnd e;
  e.outcome = OutcomeFromInt(f.outcome());
  e.steps = f.has_steps() ? f.steps() : -1;
  if (f.has_path_length()) e.path_length_m = f.path_length();
  return e;
}

namespace {

// One entry to the callbacks; a step or footer outside an episode is
// counted and skipped.
void Dispatch(const record::RecordEntry& e, const RecordCallbacks& cb, bool* in_episode,
              RecordReadStats* st) {
  ++st->entries;
  switch (e.entry_case()) {
    case record::RecordEntry::kHeader:
      *in_episode = true;
      if (cb.on_header) cb.on_header(e.header());
      break;
    case record::RecordEntry::kStep:
      if (!*in_episode) {
        ++st->orphan_entries;
        break;
      }
      if (cb.on_step) cb.on_step(e.step());
      break;
    case record::RecordEntry::kFooter:
      if (!*in_episode) {
        ++st->orphan_entries;
        break;
      }
      *in_episode = false;
      if (cb.on_footer) cb.on_footer(e.footer());
      break;
    default:
      ++st->orphan_entries;
      break;
  }
}

Status ReadStream(gpio::ZeroCopyInputStream* in, const std::string& name, const RecordCallbacks& cb,
                  RecordReadStats* stats) {
  RecordReadStats local;
  RecordReadStats* st = stats ? stats : &local;
  *st = RecordReadStats();
  record::RecordEntry e;
  bool in_episode = false;
  RecordEntryReader reader(in, name);
  while (true) {
    bool end = false, cut = false;
    NAVSAFE_RETURN_IF_ERROR(reader.Next(&e, &end, &cut));
    if (end) {
      st->truncated = cut;
      break;
    }
    Dispatch(e, cb, &in_episode, st);
  }
  return Status::Ok();
}

// An MCAP recording (navsafe/evaluator/mcap_recorder.h): the RecordEntry
// messages of its /navsafe/record channel, in file order.
Status ReadMcap(const std::string& path, const RecordCallbacks& cb, RecordReadStats* stats) {
  RecordReadStats local;
  RecordReadStats* st = stats ? stats : &local;
  *st = RecordReadStats();
  bool in_episode = false, found = false;
  record::RecordEntry e;
  const std::string want = record::RecordEntry::descriptor()->full_name();
  const Status read = mcap::ReadMessages(
      path,
      [&](const mcap::ChannelInfo& ch, const mcap::MessageView& m) -> Status {
        if (ch.message_encoding != "protobuf" || ch.schema_name != want) return Status::Ok();
        found = true;
        if (!e.ParseFromArray(m.data, static_cast<int>(m.size))) {
          return Status::Corrupt(path + ": " + ch.topic + " message " + std::to_string(m.sequence) +
                                 " is not a " + want);
        }
        Dispatch(e, cb, &in_episode, st);
        return Status::Ok();
      },
      &st->truncated);
  if (!read.ok()) return read;
  if (!found && st->entries == 0) {
    return Status::InvalidArgument(path + ": an MCAP file without a " + want +
                                   " channel (not a navsafe recording)");
  }
  return Status::Ok();
}

// The replay state machine shared by the file and buffer entry points.
class Replayer {
 public:
  Replayer(const ReplayOptions& opt, std::vector<EpisodeResult>* out, ReplayStats* st)
      : opt_(opt), out_(out), st_(st), acc_(opt.metrics) {}

  RecordCallbacks Callbacks() {
    RecordCallbacks cb;
    cb.on_header = [this](const record::EpisodeHeader& h) { Header(h); };
    cb.on_step = [this](const record::StepRecord& r) { Step(r); };
    cb.on_footer = [this](const record::EpisodeFooter& f) { Footer(f); };
    return cb;
  }

  void Finish() {
    if (open_) {
      out_->push_back(acc_.Abort("record ends without a footer"));
      open_ = false;
    }
  }

 private:
  void Header(const record::EpisodeHeader& h) {
    Finish();  // a header while open: the previous episode lost its footer
    EpisodeInfo info = InfoFromHeader(h);
    if (opt_.class_static_zone_m.size() == info.class_names.size())
      info.class_static_zone_m = opt_.class_static_zone_m;
    info.zones = opt_.zones;
    info.walls = opt_.walls;
    EpisodeKey key{opt_.source, 0, h.episode_id()};
    if (!acc_.Start(key, info).ok()) {
      ++st_->bad_headers;
      return;
    }
    open_ = true;
    ++st_->episodes;
  }
  void Step(const record::StepRecord& r) {
    if (!open_) {
      ++st_->rejected;
      return;
    }
    SampleFromStepRecord(r, &sample_);
    ++st_->samples;
    const SampleVerdict v = acc_.Add(sample_);
    if (v == SampleVerdict::kMalformed || v == SampleVerdict::kDuplicate) ++st_->rejected;
  }
  void Footer(const record::EpisodeFooter& f) {
    if (!open_) return;
    out_->push_back(acc_.End(EndFromFooter(f)));
    open_ = false;
  }

  const ReplayOptions& opt_;
  std::vector<EpisodeResult>* out_;
  ReplayStats* st_;
  EpisodeAccumulator acc_;
  WorldSample sample_;
  bool open_ = false;
};

}  // namespace

Status ReadRecordFile(const std::string& path, const RecordCallbacks& cb, RecordReadStats* stats) {
  if (mcap::IsMcapFile(path)) return ReadMcap(path, cb, stats);
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return Status::NotFound(path + ": cannot open record file");
  gpio::FileInputStream raw(fd);
  raw.SetCloseOnDelete(true);
  return ReadStream(&raw, path, cb, stats);
}

Status ReadRecordBuffer(const std::string& bytes, const RecordCallbacks& cb,
                        RecordReadStats* stats) {
  gpio::ArrayInputStream raw(bytes.data(), int(bytes.size()));
  return ReadStream(&raw, "record buffer", cb, stats);
}

Status ReplayRecordFile(const std::string& path, const ReplayOptions& opt,
                        std::vector<EpisodeResult>* out, ReplayStats* stats) {
  ReplayStats local;
  ReplayStats* st = stats ? stats : &local;
  *st = ReplayStats();
  ReplayOptions o = opt;
  if (o.source.empty()) o.source = path;
  Replayer rp(o, out, st);
  NAVSAFE_RETURN_IF_ERROR(ReadRecordFile(path, rp.Callbacks(), &st->read));
  rp.Finish();
  return Status::Ok();
}

Status ReplayRecordBuffer(const std::string& bytes, const ReplayOptions& opt,
                          std::vector<EpisodeResult>* out, ReplayStats* stats) {
  ReplayStats local;
  ReplayStats* st = stats ? stats : &local;
  *st = ReplayStats();
  Replayer rp(opt, out, st);
  NAVSAFE_RETURN_IF_ERROR(ReadRecordBuffer(bytes, rp.Callbacks(), &st->read));
  rp.Finish();
  return Status::Ok();
}

}  // namespace eval
}  // namespace navsafe
