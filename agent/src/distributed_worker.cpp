// A rollout worker of the learn/act split (see navsafe/agent/distributed.h).
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <memory>

#include "distributed_wire.h"
#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/backend.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/distributed.h"
#include "navsafe/agent/policy.h"
#include "navsafe/agent/ppo.h"
#include "navsafe/common/model.h"
#include "navsafe/common/observation.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/vec_env.h"

namespace navsafe {
namespace agent {

namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One fragment's collection state; envs and episode bookkeeping persist
// across fragments.
class Collector {
 public:
  Collector(EnvBackend* b, Policy* p, Rng* rng, int T) : b_(b), p_(p), rng_(rng), T_(T) {
    const int N = b->num_envs();
    ep_return_.assign(N, 0.0);
    ep_steps_.assign(N, 0);
    actions_.resize(N);
  }

  Status Collect(int64_t version, int index, int64_t seq, dist::Fragment* f) {
    const double t0 = NowS();
    const int N = b_->num_envs(), T = T_, D = b_->layout().size;
    const size_t n = size_t(T) * N;
    obs_.resize(n * D);
    u_.resize(n * 2);
    logp_.resize(n);
    val_.resize(n);
    rew_.resize(n);
    boot_.assign(n, 0.0f);
    last_.resize(N);
    term_.assign(n, 0);
    trunc_.assign(n, 0);
    valid_.assign(n, 1);
    ObsNormalizer& norm = p_->normalizer();
    // The fragment's own statistics, for the learner.
    pb::NormalizerState ns;
    norm.ToProto(&ns);
    delta_.Init(b_->layout(), ns.human_slots(), p_->config().network().obs_clip(),
                p_->config().network().normalize_obs());
    const uint64_t rejected0 = norm.rejected_rows();
    const ActionBox box = b_->action_box();
    RewardTerms sum;
    double speed = 0;
    int64_t invalid = 0;
    for (int t = 0; t < T; ++t) {
      const float* raw = b_->obs();
      norm.Update(raw, N);
      delta_.Update(raw, N);
      float* x = obs_.data() + size_t(t) * N * D;
      norm.Normalize(raw, N, x);
      p_->ActNormalized(x, N, /*deterministic=*/false, rng_, box, actions_.data(), &out_);
      NAVSAFE_RETURN_IF_ERROR(b_->Step(actions_.data()));
      tr_.clear();
      for (int i = 0; i < N; ++i) {
        const size_t k = size_t(t) * N + i;
        const EnvStepResult& r = b_->result(i);
        u_[2 * k] = out_.u[2 * i];
        u_[2 * k + 1] = out_.u[2 * i + 1];
        logp_[k] = out_.logp[i];
        val_[k] = out_.value[i];
        const LearnerStep ls =
            ReadStep(p_->config().ppo(), r.reward.total, r.done, r.truncated, r.outcome);
        rew_[k] = ls.reward;
        trunc_[k] = ls.truncated;
        term_[k] = ls.terminated;
        valid_[k] = r.valid;
        invalid += r.valid ? 0 : 1;
        sum += r.reward;
        speed += r.applied_v_mps;
        ep_return_[i] += r.reward.total;
        ++ep_steps_[i];
        if (r.done) {
          dist::EpisodeEnd* e = f->add_episodes();
          e->set_outcome(int(r.outcome));
          e->set_episode_return(ep_return_[i]);
          e->set_steps(ep_steps_[i]);
          e->set_truncated(r.truncated);
          ep_return_[i] = 0.0;
          ep_steps_[i] = 0;
          if (ls.truncated) tr_.push_back(i);
        }
      }
      if (!tr_.empty()) {
        const int m = int(tr_.size());
        tmp_.resize(size_t(m) * D);
        for (int j = 0; j < m; ++j) {
          std::copy_n(b_->final_obs(tr_[j]), D, tmp_.data() + size_t(j) * D);
        }
        norm.Normalize(tmp_.data(), m, tmp_.data());
        tmpv_.resize(m);
        p_->Values(tmp_.data(), m, tmpv_.data());
        for (int j = 0; j < m; ++j) boot_[size_t(t) * N + tr_[j]] = tmpv_[j];
      }
    }
    tmp_.resize(size_t(N) * D);
    norm.Normalize(b_->obs(), N, tmp_.data());
    p_->Values(tmp_.data(), N, last_.data());

    f->set_version(version);
    f->set_worker_index(index);
    f->set_seq(seq);
    f->set_steps(T);
    f->set_envs(N);
    f->set_obs_dim(D);
    f->set_obs(wire::FloatBytes(obs_.data(), obs_.size()));
    f->set_actions(wire::FloatBytes(u_.data(), u_.size()));
    f->set_logp(wire::FloatBytes(logp_.data(), n));
    f->set_values(wire::FloatBytes(val_.data(), n));
    f->set_rewards(wire::FloatBytes(rew_.data(), n));
    f->set_terminated(wire::ByteBytes(term_.data(), n));
    f->set_truncated(wire::ByteBytes(trunc_.data(), n));
    f->set_valid(wire::ByteBytes(valid_.data(), n));
    f->set_bootstrap(wire::FloatBytes(boot_.data(), n));
    f->set_last_values(wire::FloatBytes(last_.data(), size_t(N)));
    delta_.ToProto(f->mutable_norm_delta());
    f->set_sum_arrival(sum.arrival);
    f->set_sum_collision(sum.collision);
    f->set_sum_progress(sum.progress);
    f->set_sum_static_zone(sum.static_zone);
    f->set_sum_dynamic_zone(sum.dynamic_zone);
    f->set_sum_near_obstacle(sum.near_obstacle);
    f->set_sum_total(sum.total);
    f->set_sum_speed(speed);
    f->set_invalid(invalid);
    f->set_rejected_obs(int64_t(norm.rejected_rows() - rejected0));
    f->set_rollout_s(NowS() - t0);
    return Status::Ok();
  }

 private:
  EnvBackend* b_;
  Policy* p_;
  Rng* rng_;
  int T_;
  ObsNormalizer delta_;
  std::vector<double> ep_return_;
  std::vector<int> ep_steps_;
  std::vector<Action> actions_;
  PolicyOutput out_;
  std::vector<float> obs_, u_, logp_, val_, rew_, boot_, last_, tmp_, tmpv_;
  std::vector<uint8_t> term_, trunc_, valid_;
  std::vector<int> tr_;
};

bool Stopped(const WorkerOptions& o) { return o.stop != nullptr && o.stop->load(); }

}  // namespace

Status RunWorker(const WorkerOptions& opt, WorkerStats* stats) {
  WorkerStats local;
  WorkerStats& ws = stats != nullptr ? *stats : local;
  if (opt.backend != "inprocess" && opt.backend != "dds") {
    return Status::InvalidArgument("act: --backend '" + opt.backend +
                                   "': expected inprocess or dds");
  }
  int port = opt.port;
  if (port <= 0) {
    if (opt.port_file.empty()) return Status::InvalidArgument("act: no learner port given");
    NAVSAFE_RETURN_IF_ERROR(wire::ReadPortFile(opt.port_file, opt.connect_timeout_s, &port));
  }
  int fd = -1;
  NAVSAFE_RETURN_IF_ERROR(wire::Connect(opt.host, port, opt.connect_timeout_s, &fd));
  struct Closer {
    int fd;
    ~Closer() { wire::Close(fd); }
  } closer{fd};

  dist::Message m;
  dist::Hello* h = m.mutable_hello();
  h->set_protocol(dist::PROTOCOL_V1);
  h->set_name(opt.name.empty() ? "worker" : opt.name);
  h->set_pid(int64_t(getpid()));
  h->set_backend(opt.backend);
  NAVSAFE_RETURN_IF_ERROR(wire::Send(fd, m));
  dist::Message in;
  NAVSAFE_RETURN_IF_ERROR(wire::Recv(fd, 60.0, &in));
  if (in.has_stop()) return Status::InvalidArgument("learner refused: " + in.stop().reason());
  if (!in.has_welcome() || in.welcome().protocol() != dist::PROTOCOL_V1) {
    return Status::InvalidArgument("act: the learner did not welcome this worker");
  }
  const dist::Welcome w = in.welcome();
  ws.worker_index = w.worker_index();
  if (w.num_envs() < 1 || w.rollout_steps() < 1 || w.num_workers() < 1 || w.worker_index() < 0) {
    return Status::InvalidArgument("act: malformed Welcome");
  }
  pb::AgentConfig agent = w.agent();
  NAVSAFE_RETURN_IF_ERROR(ValidateAgentConfig(agent, "learner's agent config"));
  auto model = std::make_shared<Model>();
  NAVSAFE_RETURN_IF_ERROR(BuildModel(w.env(), w.env_source(), model.get()));
  const int threads = opt.threads > 0 ? opt.threads : agent.trainer().threads();
  Parallel2 par(threads == 2);

  std::unique_ptr<EnvBackend> backend;
  if (opt.backend == "inprocess") {
    VecEnvOptions vo;
    vo.num_envs = w.num_envs();
    vo.base_seed = w.env_seed();
    vo.stream = SeedStream::kTraining;
    backend = std::make_unique<InProcessBackend>(model, vo, &par);
  } else {
    DdsBackendOptions d = opt.dds;
    d.num_envs = w.num_envs();
    d.share_index = w.worker_index() % w.num_workers();
    d.share_count = w.num_workers();
    d.base_seed = w.env_seed();
    std::unique_ptr<DdsBackend> db;
    NAVSAFE_RETURN_IF_ERROR(DdsBackend::Create(d, model, &db));
    backend = std::move(db);
  }
  Policy policy(agent, backend->layout());
  policy.SetParallel(&par);
  Rng rng(w.rng_seed());
  Collector col(backend.get(), &policy, &rng, w.rollout_steps());
  spdlog::info("act: worker {} with {} {} env(s), learner {}:{}", w.worker_index(),
               backend->num_envs(), opt.backend, opt.host, port);

  bool started = false;
  dist::Message latest;  // the newest weights received, not yet used
  bool have_latest = false;
  for (;;) {
    // Take what has arrived (without waiting once newer weights are in
    // hand): a slow worker skips versions it has no time for.
    dist::Message msg;
    bool timed_out = false;
    Status st = wire::Recv(fd, have_latest ? 0.0 : 0.5, &msg, &timed_out);
    if (timed_out) {
      if (Stopped(opt)) return Status::Ok();
      if (!have_latest) continue;
    } else if (!st.ok()) {
      return Status::Unavailable("act: learner connection lost: " + st.message());
    } else if (msg.has_stop()) {
      spdlog::info("act: stopped by the learner ({}) after {} fragment(s)", msg.stop().reason(),
                   ws.fragments);
      return Status::Ok();
    } else {
      if (msg.has_weights() && msg.weights().version() > ws.last_version &&
          (!have_latest || msg.weights().version() > latest.weights().version())) {
        latest = std::move(msg);
        have_latest = true;
      }
      continue;
    }
    have_latest = false;
    msg = std::move(latest);
    const dist::Weights& wt = msg.weights();
    st = PolicyFromCheckpoint(wt.policy(), &policy);
    if (!st.ok()) return Status::InvalidArgument("act: learner weights: " + st.message());
    if (wt.num_humans() > 0 && wt.num_humans() != backend->num_humans()) {
      backend->SetNumHumans(wt.num_humans());
    }
    if (!started) {
      NAVSAFE_RETURN_IF_ERROR(backend->Reset());
      started = true;
    }
    if (Stopped(opt)) return Status::Ok();
    dist::Message out;
    NAVSAFE_RETURN_IF_ERROR(
        col.Collect(wt.version(), w.worker_index(), ws.fragments, out.mutable_fragment()));
    st = wire::Send(fd, out);
    if (!st.ok()) {
      // A learner that finished while this fragment was collected said so
      // before closing: that Stop is still readable.
      dist::Message last;
      while (wire::Recv(fd, 0.0, &last).ok()) {
        if (last.has_stop()) {
          spdlog::info("act: stopped by the learner ({}) after {} fragment(s)",
                       last.stop().reason(), ws.fragments);
          return Status::Ok();
        }
      }
      return Status::Unavailable("act: learner connection lost: " + st.message());
    }
    ws.last_version = wt.version();
    ++ws.fragments;
    ws.env_steps += int64_t(w.rollout_steps()) * backend->num_envs();
  }
}

}  // namespace agent
}  // namespace navsafe
