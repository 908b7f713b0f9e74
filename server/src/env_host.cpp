#include "navsafe/server/env_host.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <spdlog/spdlog.h>

namespace navsafe {
namespace server {

const char* VerdictName(ActionVerdict v) {
  switch (v) {
    case ActionVerdict::kAccepted:
      return "accepted";
    case ActionVerdict::kLate:
      return "late";
    case ActionVerdict::kDuplicate:
      return "duplicate";
    case ActionVerdict::kForeign:
      return "foreign";
    case ActionVerdict::kMalformed:
      return "malformed";
  }
  return "?";
}

msg::Outcome ToMsg(Outcome o) { return static_cast<msg::Outcome>(static_cast<int32_t>(o)); }

EnvHost::EnvHost(std::shared_ptr<const Model> model, const HostOptions& opt)
    : model_(std::move(model)), opt_(opt), layout_(MakeObsLayout(*model_)) {
  num_humans_ = opt_.num_humans >= 0 ? opt_.num_humans : model_->cfg.scenario().num_humans();
  slots_.resize(static_cast<size_t>(std::max(0, opt_.num_envs)));
  for (Slot& s : slots_) s.env = std::make_unique<Env>(model_);
}

Status EnvHost::Init() { return BuildConfigWorld(*model_, &base_world_); }

Status EnvHost::SetStage(int stage) {
  const auto& c = model_->cfg.curriculum();
  if (stage < 0 || stage >= c.stage_humans_size()) {
    return Status::InvalidArgument("curriculum stage " + std::to_string(stage) + " is out of [0, " +
                                   std::to_string(c.stage_humans_size()) + ")");
  }
  stage_ = stage;
  num_humans_ = c.stage_humans(stage);
  for (Slot& s : slots_) s.num_humans = -1;
  return Status::Ok();
}

Status EnvHost::SetStage(int stage, const std::vector<uint32_t>& envs) {
  const auto& c = model_->cfg.curriculum();
  if (stage < 0 || stage >= c.stage_humans_size()) {
    return Status::InvalidArgument("curriculum stage " + std::to_string(stage) + " is out of [0, " +
                                   std::to_string(c.stage_humans_size()) + ")");
  }
  if (envs.size() == slots_.size()) return SetStage(stage);
  for (uint32_t e : envs) {
    if (e < slots_.size()) slots_[e].num_humans = c.stage_humans(stage);
  }
  return Status::Ok();
}

Status EnvHost::PrepareReset(ResetRequest* r) const {
  switch (r->source) {
    case msg::RESET_STREAM:
      return Status::Ok();
    case msg::RESET_SEED:
    case msg::RESET_BENCHMARK:
      if (r->num_humans > int(msg::BOUND_HUMANS) || r->num_humans < -1) {
        return Status::InvalidArgument("num_humans " + std::to_string(r->num_humans) +
                                       " is out of range");
      }
      return Status::Ok();
    case msg::RESET_SCENARIO: {
      // Plain names below scenario_dir only: a client must not make the
      // server read arbitrary files.
      const std::string& n = r->scenario;
      if (n.empty() || n[0] == '/' || n.find("..") != std::string::npos) {
        return Status::InvalidArgument("scenario '" + n +
                                       "' must be a file name below the server's scenario_dir");
      }
      auto sc = std::make_shared<Scenario>();
      NAVSAFE_RETURN_IF_ERROR(LoadScenarioFile(*model_, opt_.scenario_dir + "/" + n, sc.get()));
      r->loaded = std::move(sc);
      return Status::Ok();
    }
    default:
      break;
  }
  return Status::InvalidArgument("reset_source " + std::to_string(int(r->source)) +
                                 " is not a ResetSource");
}

void EnvHost::FillHeader(int i, const StepInfo* info, msg::ActionSource source,
                         uint32_t action_step, msg::StepHeader* h) const {
  const Slot& s = slots_[i];
  const Env& e = *s.env;
  const WorldState& st = e.state();
  h->env_id(static_cast<uint32_t>(i));
  h->episode_id(s.episode_id);
  h->step(static_cast<uint32_t>(st.step));
  h->sim_time_s(st.step * model_->cfg.world().dt_s());
  msg::RewardTerms& rt = h->reward();
  if (info != nullptr) {
    rt.arrival(info->reward.arrival);
    rt.collision(info->reward.collision);
    rt.progress(info->reward.progress);
    rt.static_zone(info->reward.static_zone);
    rt.dynamic_zone(info->reward.dynamic_zone);
    rt.near_obstacle(info->reward.near_obstacle);
    rt.total(info->reward.total);
    h->done(info->done);
    h->truncated(info->truncated);
    h->outcome(ToMsg(info->outcome));
    h->applied_v_mps(info->applied.v_mps);
    h->applied_w_radps(info->applied.w_radps);
    h->action_clamped(info->action_clamped);
    h->action_rejected(info->action_rejected);
    h->min_scan_m(static_cast<float>(info->min_scan_m));
  } else {
    rt = msg::RewardTerms();
    h->done(false);
    h->truncated(false);
    h->outcome(msg::OUTCOME_RUNNING);
    h->applied_v_mps(0.0);
    h->applied_w_radps(0.0);
    h->action_clamped(false);
    h->action_rejected(false);
    const float* sc = e.scan();
    float m = std::numeric_limits<float>::infinity();
    for (int b = 0; b < layout_.num_beams; ++b) m = std::min(m, sc[b]);
    h->min_scan_m(m);
  }
  h->action_source(source);
  h->action_step(action_step);
  msg::RobotState& r = h->robot();
  r.x_m(st.robot.pos.x);
  r.y_m(st.robot.pos.y);
  r.theta_rad(st.robot.theta_rad);
  r.v_mps(st.robot.v_mps);
  r.w_radps(st.robot.w_radps);
  h->goal_x_m(st.goal.x);
  h->goal_y_m(st.goal.y);
  const float* obs = e.observation();
  uint32_t n = 0;
  for (int k = 0; k < layout_.max_humans; ++k) n += obs[layout_.mask_offset + k] > 0.5f ? 1u : 0u;
  h->num_humans_observed(n);
  h->state_hash(opt_.state_hash ? e.StateHash() : 0);
}

void EnvHost::FillWorld(int i, msg::WorldState* w) const {
  const Slot& s = slots_[i];
  const Env& e = *s.env;
  const WorldState& st = e.state();
  w->env_id(static_cast<uint32_t>(i));
  w->episode_id(s.episode_id);
  w->step(static_cast<uint32_t>(st.step));
  w->sim_time_s(st.step * model_->cfg.world().dt_s());
  msg::RobotState& r = w->robot();
  r.x_m(st.robot.pos.x);
  r.y_m(st.robot.pos.y);
  r.theta_rad(st.robot.theta_rad);
  r.v_mps(st.robot.v_mps);
  r.w_radps(st.robot.w_radps);
  w->robot_radius_m(model_->cfg.robot().radius_m());
  w->goal_x_m(st.goal.x);
  w->goal_y_m(st.goal.y);
  w->goal_radius_m(e.goal_radius_m());
  const auto& derived = e.derived();
  const size_t n = std::min<size_t>(st.humans.size(), msg::BOUND_HUMANS);
  w->humans().resize(n);
  for (size_t k = 0; k < n; ++k) {
    const Human& hu = st.humans[k];
    msg::HumanState& hs = w->humans()[k];
    hs.class_index(hu.class_index);
    hs.x_m(hu.pos.x);
    hs.y_m(hu.pos.y);
    hs.vx_mps(hu.vel.x);
    hs.vy_mps(hu.vel.y);
    hs.radius_m(hu.radius_m);
    const bool has_class = hu.class_index >= 0 && hu.class_index < int(model_->classes.size());
    hs.static_zone_m(has_class ? model_->classes[hu.class_index].static_zone_m : 0.0);
    if (k < derived.size()) {
      const HumanDerived& d = derived[k];
      hs.distance_m(d.d_ah_m);
      hs.dynamic_zone_m(d.dz_radius_m);
      hs.dynamic_opening_rad(d.dz_opening_rad);
      hs.dynamic_heading_rad(d.dz_heading_rad);
      hs.in_static_zone(d.in_static);
      hs.in_dynamic_zone(d.in_dynamic);
    }
  }
  w->outcome(ToMsg(st.outcome));
  w->path_length_m(st.path_length_m);
  w->state_hash(opt_.state_hash ? e.StateHash() : 0);
}

void EnvHost::FillEnd(int i, msg::Outcome outcome, msg::EpisodeEvent* ev) const {
  const Slot& s = slots_[i];
  const Env& e = *s.env;
  const WorldState& st = e.state();
  ev->env_id(static_cast<uint32_t>(i));
  ev->kind(msg::EPISODE_END);
  ev->episode_id(s.episode_id);
  ev->seed(s.seed);
  ev->scenario(e.scenario().name.substr(0, 127));
  ev->num_humans(static_cast<uint32_t>(st.humans.size()));
  ev->client_id(s.owner.client_id.substr(0, 47));
  ev->request_id(s.request_id);
  ev->start_x_m(e.scenario().robot_start.x);
  ev->start_y_m(e.scenario().robot_start.y);
  ev->goal_x_m(st.goal.x);
  ev->goal_y_m(st.goal.y);
  ev->outcome(outcome);
  ev->steps(static_cast<uint32_t>(st.step));
  ev->episode_return(s.episode_return);
  ev->path_length_m(st.path_length_m);
  ev->sim_time_s(st.step * model_->cfg.world().dt_s());
  ev->min_human_distance_m(s.min_human_dist_m);
  ev->action_timeouts(s.episode_timeouts);
}

void EnvHost::EmitRow(int i, EnvOutput* out, const msg::StepHeader& h) {
  Slot& s = slots_[i];
  if (out->rows >= 2) {
    // Programmer error (the caller must Clear() between rounds); stay
    // memory-safe and keep the newest row.
    spdlog::error("env {}: EnvOutput full; the caller did not clear it", i);
    out->rows = 1;
  }
  const int r = out->rows++;
  out->header[r] = h;
  const float* obs = s.env->observation();
  out->dim = layout_.size;
  if (out->borrow) {
    out->view[r] = obs;
  } else {
    out->view[r] = nullptr;
    out->obs[r].assign(obs, obs + layout_.size);
  }
  if (out->want_world) FillWorld(i, &out->world[r]);
  s.last_header = h;
}

void EnvHost::TrackHumans(Slot& s) {
  for (const HumanDerived& d : s.env->derived()) {
    if (s.min_human_dist_m < 0.0 || d.d_ah_m < s.min_human_dist_m) s.min_human_dist_m = d.d_ah_m;
  }
}

Status EnvHost::StartEpisode(int i, const ResetRequest& r, EnvOutput* out) {
  out->Own();  // a borrowed final row: the reset overwrites what it points at
  Slot& s = slots_[i];
  const uint64_t k = uint64_t(slots_.size());
  auto sc = std::make_shared<Scenario>();
  uint64_t seed = 0;
  uint64_t index = s.episode_count * k + uint64_t(i);
  Status st;
  switch (r.source) {
    case msg::RESET_STREAM:
      // As VecEnv::ResetEnv, including its one retry with the next index.
      for (int attempt = 0; attempt < 2; ++attempt) {
        index = s.episode_count * k + uint64_t(i);
        seed = EpisodeSeed(opt_.stream, opt_.base_seed, index);
        st = opt_.stream_benchmark
                 ? GenerateBenchmarkScenario(*model_, base_world_, opt_.benchmark_set, seed,
                                             sc.get())
                 : GenerateRandomScenario(*model_, base_world_, num_humans(i), seed, sc.get());
        if (st.ok()) break;
        spdlog::error("env {}: scenario generation failed for seed {}: {}", i, seed, st.ToString());
        ++s.episode_count;
      }
      break;
    case msg::RESET_SEED:
      seed = r.seed;
      st = GenerateRandomScenario(*model_, base_world_,
                                  r.num_humans >= 0 ? r.num_humans : num_humans(i), seed, sc.get());
      break;
    case msg::RESET_BENCHMARK: {
      seed = r.seed;
      BenchmarkSet set = opt_.benchmark_set;
      if (r.num_humans >= 0) set.num_humans = r.num_humans;
      st = GenerateBenchmarkScenario(*model_, base_world_, set, seed, sc.get());
      break;
    }
    case msg::RESET_SCENARIO:
      seed = r.seed;
      if (!r.loaded) return Status::InvalidArgument("RESET_SCENARIO without a loaded scenario");
      break;
    default:
      return Status::InvalidArgument("bad reset source");
  }
  if (!st.ok()) return st;
  // The evaluation goal radius when asked for, and for every episode of an
  // evaluation stream (a benchmark played by auto-reset or RESET_STREAM is
  // judged as in process: SPEC §0, 0.6 m on table1).
  s.env->SetEvaluationMode(
      r.evaluation || (r.source == msg::RESET_STREAM && opt_.stream == SeedStream::kEvaluation));
  std::shared_ptr<const Scenario> scen =
      r.source == msg::RESET_SCENARIO ? r.loaded : std::shared_ptr<const Scenario>(sc);
  NAVSAFE_RETURN_IF_ERROR(s.env->Reset(scen, seed, index));
  ++s.episode_count;
  s.episode_id = index;
  s.seed = seed;
  s.phase = msg::PHASE_RUNNING;
  s.has_episode = true;
  s.has_pending = false;
  s.has_accepted = false;
  s.has_command = false;
  s.last_applied = Action();
  s.episode_return = 0.0;
  s.min_human_dist_m = -1.0;
  s.episode_timeouts = 0;
  s.request_id = r.request_id;
  TrackHumans(s);

  msg::EpisodeEvent& ev = out->start;
  ev = msg::EpisodeEvent();
  ev.env_id(static_cast<uint32_t>(i));
  ev.kind(msg::EPISODE_START);
  ev.episode_id(s.episode_id);
  ev.seed(seed);
  ev.scenario(s.env->scenario().name.substr(0, 127));
  ev.num_humans(static_cast<uint32_t>(s.env->state().humans.size()));
  ev.client_id(s.owner.client_id.substr(0, 47));
  ev.request_id(r.request_id);
  ev.start_x_m(s.env->scenario().robot_start.x);
  ev.start_y_m(s.env->scenario().robot_start.y);
  ev.goal_x_m(s.env->state().goal.x);
  ev.goal_y_m(s.env->state().goal.y);
  ev.outcome(msg::OUTCOME_RUNNING);
  ev.min_human_distance_m(s.min_human_dist_m);
  out->has_start = true;

  msg::StepHeader h;
  FillHeader(i, nullptr, msg::ACTION_NONE, 0, &h);
  EmitRow(i, out, h);
  return Status::Ok();
}

Status EnvHost::Reset(int i, const ResetRequest& r, EnvOutput* out) {
  Slot& s = slots_[i];
  if (s.phase == msg::PHASE_RUNNING || s.phase == msg::PHASE_PAUSED) Abort(i, out);
  Status st = StartEpisode(i, r, out);
  if (!st.ok()) s.phase = msg::PHASE_IDLE;
  return st;
}

void EnvHost::Abort(int i, EnvOutput* out) {
  Slot& s = slots_[i];
  if (!s.has_episode || (s.phase != msg::PHASE_RUNNING && s.phase != msg::PHASE_PAUSED)) {
    if (s.phase == msg::PHASE_FINISHED) s.phase = msg::PHASE_IDLE;
    return;
  }
  msg::StepHeader h = s.last_header;
  h.done(true);
  h.truncated(true);
  h.outcome(msg::OUTCOME_ABORTED);
  h.reward(msg::RewardTerms());
  h.action_source(msg::ACTION_NONE);
  EmitRow(i, out, h);
  out->end = msg::EpisodeEvent();
  FillEnd(i, msg::OUTCOME_ABORTED, &out->end);
  out->has_end = true;
  ++s.episodes;
  s.phase = msg::PHASE_IDLE;
  s.has_pending = false;
}

bool EnvHost::Pause(int i) {
  Slot& s = slots_[i];
  if (s.phase != msg::PHASE_RUNNING) return false;
  s.phase = msg::PHASE_PAUSED;
  s.has_pending = false;
  return true;
}

bool EnvHost::Resume(int i, EnvOutput* out) {
  Slot& s = slots_[i];
  if (s.phase != msg::PHASE_PAUSED) return false;
  s.phase = msg::PHASE_RUNNING;
  s.has_pending = false;
  s.has_command = false;
  EmitRow(i, out, s.last_header);
  return true;
}

ActionVerdict EnvHost::Offer(int i, uint64_t episode_id, uint32_t step, const Action& a,
                             const PeerId& sender) {
  ++counters_.actions_received;
  auto verdict = [this](ActionVerdict v) {
    switch (v) {
      case ActionVerdict::kAccepted:
        ++counters_.actions_applied;
        break;
      case ActionVerdict::kLate:
        ++counters_.actions_late;
        break;
      case ActionVerdict::kDuplicate:
        ++counters_.actions_duplicate;
        break;
      case ActionVerdict::kForeign:
        ++counters_.actions_foreign;
        break;
      case ActionVerdict::kMalformed:
        ++counters_.actions_malformed;
        break;
    }
    return v;
  };
  if (i < 0 || i >= num_envs()) return verdict(ActionVerdict::kMalformed);
  Slot& s = slots_[i];
  if (s.owner.set && s.owner.prefix != sender) return verdict(ActionVerdict::kForeign);
  if (!s.has_episode) return verdict(ActionVerdict::kMalformed);
  if (episode_id < s.episode_id) return verdict(ActionVerdict::kLate);
  if (episode_id > s.episode_id) return verdict(ActionVerdict::kMalformed);
  const uint32_t cur = static_cast<uint32_t>(s.env->state().step);
  if (step > cur) return verdict(ActionVerdict::kMalformed);
  if (opt_.realtime) {
    // The latest command wins; one answering an older observation than the
    // command already held is late.
    if (s.phase != msg::PHASE_RUNNING) return verdict(ActionVerdict::kLate);
    if (s.has_command && step < s.command_step) return verdict(ActionVerdict::kLate);
    s.has_command = true;
    s.command = a;
    s.command_step = step;
    return verdict(ActionVerdict::kAccepted);
  }
  if (step < cur) {
    const bool dup = s.has_accepted && s.accepted_episode == episode_id && s.accepted_step == step;
    return verdict(dup ? ActionVerdict::kDuplicate : ActionVerdict::kLate);
  }
  if (s.has_pending) return verdict(ActionVerdict::kDuplicate);
  if (s.phase != msg::PHASE_RUNNING) return verdict(ActionVerdict::kLate);
  s.has_pending = true;
  s.pending = a;
  s.has_accepted = true;
  s.accepted_episode = episode_id;
  s.accepted_step = step;
  return verdict(ActionVerdict::kAccepted);
}

void EnvHost::CountTimeout(int i) {
  ++counters_.action_timeouts;
  ++slots_[i].episode_timeouts;
}

void EnvHost::Step(int i, msg::ActionSource source, EnvOutput* out) {
  Slot& s = slots_[i];
  Action a;
  switch (source) {
    case msg::ACTION_CLIENT:
      a = s.pending;
      break;
    case msg::ACTION_HOLD:
      a = s.last_applied;
      break;
    case msg::ACTION_LATEST:
      a = s.has_command ? s.command : Action();
      break;
    default:
      a = Action();
      break;
  }
  s.has_pending = false;
  const uint32_t answered = static_cast<uint32_t>(s.env->state().step);
  const StepInfo info = s.env->Step(a);
  s.last_applied = info.applied;
  ++s.steps;
  s.episode_return += info.reward.total;
  TrackHumans(s);
  msg::StepHeader h;
  FillHeader(i, &info, source, answered, &h);
  EmitRow(i, out, h);
  if (!info.done) return;
  out->end = msg::EpisodeEvent();
  FillEnd(i, ToMsg(info.outcome), &out->end);
  out->has_end = true;
  ++s.episodes;
  s.phase = msg::PHASE_FINISHED;
  if (opt_.auto_reset || opt_.realtime) {
    ResetRequest r;
    Status st = StartEpisode(i, r, out);
    if (!st.ok()) {
      spdlog::error("env {}: automatic reset failed: {}", i, st.ToString());
      s.phase = msg::PHASE_IDLE;
    }
  }
}

EnvCounters EnvHost::SumEnvCounters() const {
  EnvCounters c;
  for (const Slot& s : slots_) {
    const EnvCounters& e = s.env->counters();
    c.steps += e.steps;
    c.episodes += e.episodes;
    c.actions_clamped += e.actions_clamped;
    c.actions_nonfinite += e.actions_nonfinite;
    c.nonfinite_state += e.nonfinite_state;
    c.collision_disagreements += e.collision_disagreements;
  }
  return c;
}

uint64_t EnvHost::total_steps() const {
  uint64_t n = 0;
  for (const Slot& s : slots_) n += s.steps;
  return n;
}

uint64_t EnvHost::total_episodes() const {
  uint64_t n = 0;
  for (const Slot& s : slots_) n += s.episodes;
  return n;
}

}  // namespace server
}  // namespace navsafe
