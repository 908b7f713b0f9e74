#include "navsafe/agent/trainer.h"

#include <google/protobuf/text_format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/common/file_io.h"

namespace navsafe {
namespace agent {

namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string Hms(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = static_cast<long>(s + 0.5);
  char b[32];
  std::snprintf(b, sizeof(b), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

std::string Si(double v) {
  char b[32];
  if (v >= 1e6) {
    std::snprintf(b, sizeof(b), "%.2fM", v / 1e6);
  } else if (v >= 1e3) {
    std::snprintf(b, sizeof(b), "%.1fk", v / 1e3);
  } else {
    std::snprintf(b, sizeof(b), "%.0f", v);
  }
  return b;
}

}  // namespace

std::string UpdateLog::ToJson() const {
  const bool any = episodes > 0;
  const double nan = std::nan("");
  // Six significant digits are plenty for a log and keep the lines short;
  // NaN/inf are written as null.
  auto J = [](double v) {
    if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    char b[32];
    std::snprintf(b, sizeof(b), "%.6g", v);
    return std::strtod(b, nullptr);
  };
  nlohmann::ordered_json o;
  o["update"] = update;
  o["env_steps"] = env_steps;
  o["elapsed_s"] = J(elapsed_s);
  o["steps_per_s"] = J(steps_per_s);
  o["rollout_s"] = J(rollout_s);
  o["learn_s"] = J(learn_s);
  o["eta_s"] = J(eta_s);
  o["stage"] = stage;
  o["num_humans"] = num_humans;
  o["episodes"] = episodes;
  o["success_rate"] = J(any ? success_rate : nan);
  o["collision_rate"] = J(any ? collision_rate : nan);
  o["timeout_rate"] = J(any ? timeout_rate : nan);
  o["mean_return"] = J(any ? mean_return : nan);
  o["mean_episode_steps"] = J(any ? mean_episode_steps : nan);
  o["mean_speed_mps"] = J(mean_speed_mps);
  o["reward"] = {{"arrival", J(reward.arrival)},
                 {"collision", J(reward.collision)},
                 {"progress", J(reward.progress)},
                 {"static_zone", J(reward.static_zone)},
                 {"dynamic_zone", J(reward.dynamic_zone)},
                 {"near_obstacle", J(reward.near_obstacle)},
                 {"total", J(reward.total)}};
  o["invalid_transitions"] = invalid_transitions;
  o["rejected_obs"] = rejected_obs;
  o["policy_loss"] = J(ppo.policy_loss);
  o["value_loss"] = J(ppo.value_loss);
  o["entropy"] = J(ppo.entropy);
  o["approx_kl"] = J(ppo.approx_kl);
  o["clip_fraction"] = J(ppo.clip_fraction);
  o["explained_variance"] = J(ppo.explained_variance);
  o["grad_norm"] = J(ppo.grad_norm);
  o["learning_rate"] = J(ppo.learning_rate);
  o["epochs"] = ppo.epochs;
  o["minibatches"] = ppo.minibatches;
  o["log_std"] = {J(log_std[0]), J(log_std[1])};
  return o.dump();
}

uint64_t ResumeEnvSeed(uint64_t seed, int64_t updates) {
  return updates == 0 ? seed : MixSeed(seed, 0x726573756d650000ULL + uint64_t(updates));
}

Trainer::Trainer(const TrainerOptions& opt, EnvBackend* backend, Parallel2* par)
    : opt_(opt), backend_(backend), par_(par) {
  FillAgentDefaults(&opt_.agent);
}

Status Trainer::Init() {
  NAVSAFE_RETURN_IF_ERROR(ValidateAgentConfig(opt_.agent, "agent config"));
  const pb::PpoConfig& p = opt_.agent.ppo();
  if (backend_->num_envs() != p.num_envs()) {
    return Status::InvalidArgument("backend has " + std::to_string(backend_->num_envs()) +
                                   " envs, ppo.num_envs is " + std::to_string(p.num_envs()));
  }
  policy_ = std::make_unique<Policy>(opt_.agent, backend_->layout());
  policy_->Init(opt_.agent.trainer().seed());
  policy_->SetParallel(par_);
  updater_ = std::make_unique<PpoUpdater>(p, &policy_->net(), par_);
  curriculum_ = std::make_unique<Curriculum>(opt_.env.curriculum(), backend_->num_humans());
  rng_.Seed(MixSeed(opt_.agent.trainer().seed(), 0x747261696e6572ULL));
  buf_.Resize(p.rollout_steps(), p.num_envs(), backend_->layout().size);
  const int n = backend_->num_envs();
  ep_return_.assign(n, 0.0);
  ep_steps_.assign(n, 0);
  actions_.resize(n);
  env_steps_ = updates_ = episodes_ = 0;
  started_ = false;
  return Status::Ok();
}

void Trainer::ToCheckpoint(pb::Checkpoint* c) const {
  PolicyToCheckpoint(*policy_, c);
  *c->mutable_env() = opt_.env;
  AdamToCheckpoint(updater_->adam(), c);
  c->set_env_steps(env_steps_);
  c->set_updates(updates_);
  c->set_episodes(episodes_);
  const Rng::State st = rng_.GetState();
  auto* r = c->mutable_rng();
  r->clear_s();
  for (uint64_t s : st.s) r->add_s(s);
  r->set_spare_normal(st.spare);
  r->set_spare_valid(st.has_spare);
  c->set_curriculum_stage(curriculum_->stage());
  c->set_num_humans(backend_->num_humans());
}

Status Trainer::SaveCheckpoint(const std::string& path) const {
  pb::Checkpoint c;
  ToCheckpoint(&c);
  return WriteCheckpointFile(path, c);
}

Status Trainer::Resume(const std::string& path) {
  if (!policy_) return Status::Internal("Trainer::Resume before Init");
  if (started_) return Status::Internal("Trainer::Resume after training started");
  pb::Checkpoint c;
  NAVSAFE_RETURN_IF_ERROR(ReadCheckpointFile(path, &c));
  TrainingState ts;
  NAVSAFE_RETURN_IF_ERROR(
      RestoreTraining(c, path, opt_.agent, opt_.env, policy_.get(), &updater_->adam(), &ts));
  rng_.SetState(ts.rng);
  env_steps_ = ts.env_steps;
  updates_ = ts.updates;
  episodes_ = ts.episodes;
  curriculum_->SetStage(ts.curriculum_stage);
  return Status::Ok();
}

Status Trainer::InitFrom(const std::string& path) {
  if (!policy_) return Status::Internal("Trainer::InitFrom before Init");
  if (started_) return Status::Internal("Trainer::InitFrom after training started");
  pb::Checkpoint c;
  NAVSAFE_RETURN_IF_ERROR(ReadCheckpointFile(path, &c));
  const Status st = PolicyFromCheckpoint(c, policy_.get());
  if (!st.ok())
    return Status::InvalidArgument(path + ": cannot warm-start from it: " + st.message());
  curriculum_->SetStage(c.curriculum_stage());
  return Status::Ok();
}

Status Trainer::Start() {
  if (opt_.env.curriculum().enabled()) backend_->SetNumHumans(curriculum_->num_humans());
  NAVSAFE_RETURN_IF_ERROR(backend_->Reset());
  std::fill(ep_return_.begin(), ep_return_.end(), 0.0);
  std::fill(ep_steps_.begin(), ep_steps_.end(), 0);
  started_ = true;
  if (!opt_.out_dir.empty()) {
    NAVSAFE_RETURN_IF_ERROR(MakeOutDir(opt_.out_dir));
    log_file_.open(opt_.out_dir + "/train_log.jsonl", std::ios::app);
    if (!log_file_) return Status::IoError(opt_.out_dir + "/train_log.jsonl: cannot open");
    std::string text;
    google::protobuf::TextFormat::PrintToString(opt_.agent, &text);
    std::ofstream(opt_.out_dir + "/agent_config.pbtxt") << text;
    google::protobuf::TextFormat::PrintToString(opt_.env, &text);
    std::ofstream(opt_.out_dir + "/env_config.pbtxt") << text;
  }
  return Status::Ok();
}

void RolloutTally::Finish(UpdateLog* log) const {
  const double inv = steps > 0 ? 1.0 / steps : 0.0;
  log->reward.arrival = sum.arrival * inv;
  log->reward.collision = sum.collision * inv;
  log->reward.progress = sum.progress * inv;
  log->reward.static_zone = sum.static_zone * inv;
  log->reward.dynamic_zone = sum.dynamic_zone * inv;
  log->reward.near_obstacle = sum.near_obstacle * inv;
  log->reward.total = sum.total * inv;
  log->mean_speed_mps = speed * inv;
  if (log->episodes > 0) {
    const double e = 1.0 / log->episodes;
    log->success_rate = successes * e;
    log->collision_rate = collisions * e;
    log->timeout_rate = timeouts * e;
    log->mean_return = episode_return * e;
    log->mean_episode_steps = episode_steps * e;
  }
}

Status Trainer::Collect(UpdateLog* log) {
  const int N = backend_->num_envs(), T = buf_.T, D = buf_.obs_dim;
  const ActionBox box = backend_->action_box();
  ObsNormalizer& norm = policy_->normalizer();
  RolloutTally tally;
  RewardTerms& sum = tally.sum;
  const uint64_t rejected0 = norm.rejected_rows();
  for (int t = 0; t < T; ++t) {
    const float* raw = backend_->obs();
    norm.Update(raw, N);
    float* x = buf_.obs_row(buf_.index(t, 0));
    norm.Normalize(raw, N, x);
    policy_->ActNormalized(x, N, /*deterministic=*/false, &rng_, box, actions_.data(), &out_);
    NAVSAFE_RETURN_IF_ERROR(backend_->Step(actions_.data()));
    trunc_.clear();
    for (int i = 0; i < N; ++i) {
      const size_t k = buf_.index(t, i);
      const EnvStepResult& r = backend_->result(i);
      buf_.actions[2 * k] = out_.u[2 * i];
      buf_.actions[2 * k + 1] = out_.u[2 * i + 1];
      buf_.logp[k] = out_.logp[i];
      buf_.values[k] = out_.value[i];
      const LearnerStep ls =
          ReadStep(opt_.agent.ppo(), r.reward.total, r.done, r.truncated, r.outcome);
      buf_.rewards[k] = ls.reward;
      buf_.truncated[k] = ls.truncated;
      buf_.terminated[k] = ls.terminated;
      buf_.valid[k] = r.valid;
      buf_.bootstrap[k] = 0.0f;
      if (!r.valid) ++log->invalid_transitions;
      sum += r.reward;
      tally.speed += r.applied_v_mps;
      tally.steps += 1;
      ep_return_[i] += r.reward.total;
      ++ep_steps_[i];
      if (r.done) {
        ++log->episodes;
        ++episodes_;
        tally.AddEpisode(r.outcome, r.truncated, ep_return_[i], ep_steps_[i]);
        if (curriculum_->Record(r.outcome, ep_return_[i])) {
          backend_->SetNumHumans(curriculum_->num_humans());
        }
        ep_return_[i] = 0.0;
        ep_steps_[i] = 0;
        if (ls.truncated) trunc_.push_back(i);
      }
    }
    // Timeouts bootstrap from the value of their true final observation.
    if (!trunc_.empty()) {
      const int m = static_cast<int>(trunc_.size());
      tmp_obs_.resize(size_t(m) * D);
      for (int j = 0; j < m; ++j) {
        std::copy_n(backend_->final_obs(trunc_[j]), D, tmp_obs_.data() + size_t(j) * D);
      }
      norm.Normalize(tmp_obs_.data(), m, tmp_obs_.data());
      tmp_val_.resize(m);
      policy_->Values(tmp_obs_.data(), m, tmp_val_.data());
      for (int j = 0; j < m; ++j) buf_.bootstrap[buf_.index(t, trunc_[j])] = tmp_val_[j];
    }
  }
  // V of the observations after the last step.
  tmp_obs_.resize(size_t(N) * D);
  norm.Normalize(backend_->obs(), N, tmp_obs_.data());
  policy_->Values(tmp_obs_.data(), N, buf_.last_values.data());

  tally.Finish(log);
  log->rejected_obs = int64_t(norm.rejected_rows() - rejected0);
  env_steps_ += static_cast<int64_t>(tally.steps);
  return Status::Ok();
}

Status Trainer::RunUpdate(UpdateLog* log) {
  if (!policy_) return Status::Internal("Trainer::RunUpdate before Init");
  if (!started_) {
    NAVSAFE_RETURN_IF_ERROR(Start());
    train_start_s_ = NowS();
    steps_at_start_ = env_steps_;
  }
  if (total_steps_ <= 0) total_steps_ = opt_.agent.trainer().total_steps();
  *log = UpdateLog();
  const double t0 = NowS();
  NAVSAFE_RETURN_IF_ERROR(Collect(log));
  const double t1 = NowS();
  const pb::PpoConfig& p = opt_.agent.ppo();
  ComputeGae(p.gamma(), p.gae_lambda(), &buf_);
  // Schedules run over the whole run, from the progress at the start of the update.
  const PpoSchedule sched =
      ScheduleAt(p, double(env_steps_ - buf_.size()) / double(std::max<int64_t>(1, total_steps_)));
  log->ppo = updater_->Update(buf_, sched.learning_rate, &rng_, sched.log_std_cap);
  const double t2 = NowS();
  ++updates_;
  for (size_t j = 0; j < buf_.values.size(); ++j) {
    if (!std::isfinite(buf_.values[j])) {
      return Status::Internal("non-finite value estimate in the rollout (diverged)");
    }
  }
  const auto ls = policy_->net().log_std();
  if (!std::isfinite(ls[0]) || !std::isfinite(ls[1])) {
    return Status::Internal("non-finite log_std after the update (diverged)");
  }
  log->update = updates_;
  log->env_steps = env_steps_;
  log->rollout_s = t1 - t0;
  log->learn_s = t2 - t1;
  log->elapsed_s = t2 - train_start_s_;
  log->steps_per_s = buf_.size() / std::max(1e-9, t2 - t0);
  const double rate = double(env_steps_ - steps_at_start_) / std::max(1e-9, log->elapsed_s);
  log->eta_s = double(std::max<int64_t>(0, total_steps_ - env_steps_)) / std::max(1e-9, rate);
  log->stage = curriculum_->stage();
  log->num_humans = backend_->num_humans();
  log->log_std[0] = ls[0];
  log->log_std[1] = ls[1];
  if (log_file_.is_open()) {
    log_file_ << log->ToJson() << "\n";
    log_file_.flush();
  }
  if (on_update_) on_update_(*log);
  return Status::Ok();
}

void Trainer::PrintProgress(const UpdateLog& l, int64_t total) const {
  char line[320];
  const double pct = 100.0 * double(l.env_steps) / double(std::max<int64_t>(1, total));
  if (l.episodes > 0) {
    std::snprintf(line, sizeof(line),
                  "[%s] %s/%s steps (%.1f%%) | %s steps/s | succ %.2f coll %.2f tout %.2f | "
                  "v %.2f m/s | stage %d (%d humans) | kl %.4f | ETA %s",
                  VariantName(opt_.agent.variant()), Si(double(l.env_steps)).c_str(),
                  Si(double(total)).c_str(), pct, Si(l.steps_per_s).c_str(), l.success_rate,
                  l.collision_rate, l.timeout_rate, l.mean_speed_mps, l.stage, l.num_humans,
                  l.ppo.approx_kl, Hms(l.eta_s).c_str());
  } else {
    std::snprintf(line, sizeof(line),
                  "[%s] %s/%s steps (%.1f%%) | %s steps/s | no episode ended | stage %d | ETA %s",
                  VariantName(opt_.agent.variant()), Si(double(l.env_steps)).c_str(),
                  Si(double(total)).c_str(), pct, Si(l.steps_per_s).c_str(), l.stage,
                  Hms(l.eta_s).c_str());
  }
  std::fprintf(stderr, "%s\n", line);
}

Status Trainer::Train(int64_t total_steps) {
  total_steps_ = total_steps > 0 ? total_steps : opt_.agent.trainer().total_steps();
  const pb::TrainerConfig& tc = opt_.agent.trainer();
  const bool write = !opt_.out_dir.empty();
  UpdateLog log;
  while (env_steps_ < total_steps_) {
    if (opt_.stop != nullptr && opt_.stop->load()) break;
    NAVSAFE_RETURN_IF_ERROR(RunUpdate(&log));
    if (opt_.progress && tc.print_every_updates() > 0 && updates_ % tc.print_every_updates() == 0) {
      PrintProgress(log, total_steps_);
    }
    if (write && tc.checkpoint_every_updates() > 0 &&
        updates_ % tc.checkpoint_every_updates() == 0) {
      NAVSAFE_RETURN_IF_ERROR(SaveCheckpoint(opt_.out_dir + "/latest.ckpt"));
    }
    if (write && tc.checkpoint_keep_every() > 0 && updates_ % tc.checkpoint_keep_every() == 0) {
      char name[64];
      std::snprintf(name, sizeof(name), "/ckpt_%08lld.ckpt", static_cast<long long>(updates_));
      NAVSAFE_RETURN_IF_ERROR(SaveCheckpoint(opt_.out_dir + name));
    }
  }
  if (write) {
    // A resumed run already at its total never started: its folder may not
    // exist yet.
    NAVSAFE_RETURN_IF_ERROR(MakeOutDir(opt_.out_dir));
    NAVSAFE_RETURN_IF_ERROR(SaveCheckpoint(opt_.out_dir + "/latest.ckpt"));
    if (env_steps_ >= total_steps_) {
      NAVSAFE_RETURN_IF_ERROR(SaveCheckpoint(opt_.out_dir + "/final.ckpt"));
    }
  }
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
