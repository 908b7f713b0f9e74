#include "navsafe/common/record.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/util/delimited_message_util.h>

#include <fcntl.h>
#include <unistd.h>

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

Status RecordWriter::Open(const std::string& path, bool append) {
  out_.open(path, std::ios::binary | (append ? std::ios::app : std::ios::trunc));
  if (!out_) return Status::IoError(path + ": cannot open record file for writing");
  return Status::Ok();
}

Status RecordWriter::Write(const record::RecordEntry& e) {
  if (!google::protobuf::util::SerializeDelimitedToOstream(e, &out_)) {
    return Status::IoError("record write failed");
  }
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
  return out_ ? Status::Ok() : Status::IoError("record flush failed");
}

Status RecordWriter::Close() {
  out_.close();
  return Status::Ok();
}

Status ReadRecords(const std::string& path, std::vector<EpisodeRecord>* out, bool* truncated) {
  if (truncated) *truncated = false;
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return Status::NotFound(path + ": cannot open record file");
  google::protobuf::io::FileInputStream raw(fd);
  raw.SetCloseOnDelete(true);
  out->clear();
  EpisodeRecord cur;
  bool in_episode = false;
  while (true) {
    record::RecordEntry e;
    bool clean_eof = false;
    if (!google::protobuf::util::ParseDelimitedFromZeroCopyStream(&e, &raw, &clean_eof)) {
      if (!clean_eof && truncated) *truncated = true;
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
