// The learner of the learn/act split (see navsafe/agent/distributed.h).
#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "distributed_wire.h"
#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/distributed.h"
#include "navsafe/agent/policy.h"
#include "navsafe/agent/ppo.h"
#include "navsafe/agent/trainer.h"
#include "navsafe/common/curriculum.h"
#include "navsafe/common/file_io.h"
#include "navsafe/common/model.h"
#include "navsafe/common/observation.h"
#include "navsafe/common/rng.h"

namespace navsafe {
namespace agent {

namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Status MergeStats(const pb::RunningStats& d, pb::RunningStats* a, const char* name) {
  if (!(d.count() > 0.0)) return Status::Ok();
  const int dim = d.mean_size();
  if (d.var_size() != dim) {
    return Status::InvalidArgument(std::string("normaliser delta '") + name + "' has " +
                                   std::to_string(dim) + " means and " +
                                   std::to_string(d.var_size()) + " variances");
  }
  RunningStats s;
  if (a->mean_size() == dim && a->var_size() == dim) {
    s.count = a->count();
    s.mean.assign(a->mean().begin(), a->mean().end());
    s.var.assign(a->var().begin(), a->var().end());
  } else if (!(a->count() > 0.0)) {
    s.Reset(dim);
  } else {
    return Status::InvalidArgument(std::string("normaliser '") + name + "' has dimension " +
                                   std::to_string(a->mean_size()) + ", the delta " +
                                   std::to_string(dim));
  }
  for (int j = 0; j < dim; ++j) {
    if (!std::isfinite(d.mean(j)) || !(d.var(j) >= 0.0)) {
      return Status::InvalidArgument(std::string("normaliser delta '") + name +
                                     "' holds a non-finite mean or a negative variance");
    }
  }
  s.Merge(d.count(), std::vector<double>(d.mean().begin(), d.mean().end()),
          std::vector<double>(d.var().begin(), d.var().end()));
  a->set_count(s.count);
  a->clear_mean();
  a->clear_var();
  for (int j = 0; j < dim; ++j) {
    a->add_mean(s.mean[j]);
    a->add_var(s.var[j]);
  }
  return Status::Ok();
}

std::string Hms(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = static_cast<long>(s + 0.5);
  char b[32];
  std::snprintf(b, sizeof(b), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

}  // namespace

Status MergeNormalizerState(const pb::NormalizerState& delta, pb::NormalizerState* into) {
  NAVSAFE_RETURN_IF_ERROR(MergeStats(delta.scan(), into->mutable_scan(), "scan"));
  NAVSAFE_RETURN_IF_ERROR(MergeStats(delta.human(), into->mutable_human(), "human"));
  return MergeStats(delta.robot(), into->mutable_robot(), "robot");
}

// ----------------------------------------------------------------- Impl --

namespace {

struct Conn {
  int fd = -1;
  int64_t serial = 0;  // connection number (seeds)
  int index = -1;      // worker index once welcomed
  std::string name;
  bool welcomed = false;
  bool closed = false;  // main thread's view
  std::thread reader;
};

struct Event {
  enum Kind { kConnected, kMessage, kClosed } kind = kMessage;
  std::shared_ptr<Conn> conn;
  dist::Message msg;
  std::string why;
};

}  // namespace

class Learner::Impl {
 public:
  explicit Impl(const LearnerOptions& o) : opt(o) { FillAgentDefaults(&opt.agent); }
  ~Impl() { Shutdown(); }

  LearnerOptions opt;
  std::shared_ptr<Model> model;
  ObsLayout layout;
  std::unique_ptr<Parallel2> par;
  std::unique_ptr<Policy> policy;
  std::unique_ptr<PpoUpdater> updater;
  std::unique_ptr<Curriculum> curriculum;
  Rng rng;
  RolloutBuffer buf;
  int64_t episodes = 0;
  int64_t total = 0;
  LearnerStats stats;
  int listen_fd = -1;
  int port = 0;
  std::thread acceptor;
  std::atomic<int> open_conns{0};          // reader threads running
  std::atomic<uint64_t> stats_refused{0};  // connections refused at the cap
  std::atomic<bool> shutdown{false};
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Event> events;
  std::vector<std::shared_ptr<Conn>> conns;  // main thread
  int64_t next_serial = 0;
  std::ofstream log_file;
  double start_s = 0.0;
  int64_t steps_at_start = 0;

  int K() const {
    const int k = opt.fragments_per_update > 0 ? opt.fragments_per_update : opt.workers;
    return std::max(1, k);
  }

  void Push(Event e) {
    {
      std::lock_guard<std::mutex> l(mu);
      events.push_back(std::move(e));
    }
    cv.notify_one();
  }

  bool Pop(Event* e, double timeout_s) {
    std::unique_lock<std::mutex> l(mu);
    if (!cv.wait_for(l, std::chrono::milliseconds(int64_t(timeout_s * 1000)),
                     [&] { return !events.empty(); })) {
      return false;
    }
    *e = std::move(events.front());
    events.pop_front();
    return true;
  }

  void ReaderLoop(std::shared_ptr<Conn> c) {
    struct Count {
      std::atomic<int>* n;
      ~Count() { --*n; }
    } count{&open_conns};
    for (;;) {
      dist::Message m;
      bool timed_out = false;
      Status st = wire::Recv(c->fd, 0.5, &m, &timed_out);
      if (timed_out) {
        if (shutdown.load()) return;
        continue;
      }
      if (!st.ok()) {
        Event e;
        e.kind = Event::kClosed;
        e.conn = c;
        e.why = st.message();
        Push(std::move(e));
        return;
      }
      Event e;
      e.kind = Event::kMessage;
      e.conn = c;
      e.msg = std::move(m);
      Push(std::move(e));
    }
  }

  void AcceptLoop() {
    uint64_t refused = 0;
    while (!shutdown.load()) {
      int fd = -1;
      if (!wire::Accept(listen_fd, 0.2, &fd).ok()) continue;
      // A bounded number of connections (each has a reader thread): more
      // are closed at once, counted and logged (the first ones, then one in
      // 1000).
      if (open_conns.load() >= wire::kMaxConnections) {
        wire::Close(fd);
        if (refused++ % 1000 == 0) {
          spdlog::warn("learner: {} connection(s) refused: {} are open already (the limit)",
                       refused, wire::kMaxConnections);
        }
        stats_refused.store(refused);
        continue;
      }
      ++open_conns;
      auto c = std::make_shared<Conn>();
      c->fd = fd;
      c->serial = next_serial++;  // only this thread writes it
      c->reader = std::thread([this, c] { ReaderLoop(c); });
      Event e;
      e.kind = Event::kConnected;
      e.conn = c;
      Push(std::move(e));
    }
  }

  void Shutdown() {
    if (shutdown.exchange(true)) return;
    if (acceptor.joinable()) acceptor.join();
    wire::Close(listen_fd);
    listen_fd = -1;
    // Connections known to the main thread and those still in the queue.
    std::vector<std::shared_ptr<Conn>> all = conns;
    {
      std::lock_guard<std::mutex> l(mu);
      for (const Event& e : events) {
        if (e.kind == Event::kConnected) all.push_back(e.conn);
      }
      events.clear();
    }
    for (auto& c : all) {
      if (c->fd >= 0) ::shutdown(c->fd, SHUT_RDWR);
      if (c->reader.joinable()) c->reader.join();
      wire::Close(c->fd);
      c->fd = -1;
    }
    conns.clear();
  }

  int LiveWorkers() const {
    int n = 0;
    for (const auto& c : conns) n += (c->welcomed && !c->closed) ? 1 : 0;
    return n;
  }

  void Drop(const std::shared_ptr<Conn>& c, const std::string& why) {
    if (c->closed) return;
    c->closed = true;
    ::shutdown(c->fd, SHUT_RDWR);
    spdlog::warn("learner: worker {} ({}) left: {}", c->index, c->name, why);
  }

  dist::Message WeightsMessage() const {
    dist::Message m;
    dist::Weights* w = m.mutable_weights();
    w->set_version(stats.updates);
    PolicyToCheckpoint(*policy, w->mutable_policy());
    w->set_num_humans(curriculum->num_humans());
    return m;
  }

  void SendTo(const std::shared_ptr<Conn>& c, const dist::Message& m) {
    if (c->closed) return;
    Status st = wire::Send(c->fd, m);
    if (!st.ok()) Drop(c, st.message());
  }

  void Welcome(const std::shared_ptr<Conn>& c, const dist::Hello& h) {
    if (h.protocol() != dist::PROTOCOL_V1) {
      dist::Message m;
      m.mutable_stop()->set_reason("protocol version " + std::to_string(int(h.protocol())) +
                                   ", the learner speaks " +
                                   std::to_string(int(dist::PROTOCOL_V1)));
      SendTo(c, m);
      Drop(c, "wrong protocol version");
      return;
    }
    // Lowest free index (a replacement worker takes the share of the one
    // it replaces).
    int index = 0;
    for (bool taken = true; taken; ++index) {
      taken = false;
      for (const auto& o : conns) taken |= o->welcomed && !o->closed && o->index == index;
      if (!taken) break;
    }
    c->index = index;
    c->name = h.name() + " pid " + std::to_string(h.pid()) + " (" + h.backend() + ")";
    c->welcomed = true;
    ++stats.workers_seen;
    const uint64_t seed = opt.agent.trainer().seed();
    dist::Message m;
    dist::Welcome* w = m.mutable_welcome();
    w->set_protocol(dist::PROTOCOL_V1);
    w->set_worker_index(index);
    w->set_num_workers(std::max(opt.workers, index + 1));
    *w->mutable_agent() = opt.agent;
    *w->mutable_env() = model->cfg;
    w->set_env_source(opt.env_source);
    w->set_num_envs(std::max(1, opt.agent.ppo().num_envs() / K()));
    w->set_env_seed(
        MixSeed(ResumeEnvSeed(seed, stats.updates), 0x776f726b00000000ULL + uint64_t(c->serial)));
    w->set_rng_seed(MixSeed(seed, 0x726e6700000000ULL + uint64_t(c->serial)));
    w->set_rollout_steps(opt.agent.ppo().rollout_steps());
    SendTo(c, m);
    SendTo(c, WeightsMessage());
    spdlog::info("learner: worker {} joined: {}", index, c->name);
  }

  // Checks a fragment of the current version against the config.
  Status CheckFragment(const dist::Fragment& f) const {
    const int T = opt.agent.ppo().rollout_steps();
    if (f.steps() != T) {
      return Status::InvalidArgument("fragment of " + std::to_string(f.steps()) +
                                     " steps, expected " + std::to_string(T));
    }
    if (f.envs() < 1 || f.envs() > 65536) {
      return Status::InvalidArgument("fragment with " + std::to_string(f.envs()) + " envs");
    }
    if (f.obs_dim() != layout.size) {
      return Status::InvalidArgument("fragment observations of " + std::to_string(f.obs_dim()) +
                                     " floats, expected " + std::to_string(layout.size));
    }
    const size_t n = size_t(f.steps()) * size_t(f.envs()), d = size_t(layout.size);
    const std::pair<const std::string*, size_t> sizes[] = {
        {&f.obs(), n * d * 4},   {&f.actions(), n * 8},
        {&f.logp(), n * 4},      {&f.values(), n * 4},
        {&f.rewards(), n * 4},   {&f.terminated(), n},
        {&f.truncated(), n},     {&f.valid(), n},
        {&f.bootstrap(), n * 4}, {&f.last_values(), size_t(f.envs()) * 4}};
    for (const auto& [b, want] : sizes) {
      if (b->size() != want) {
        return Status::InvalidArgument("fragment array of " + std::to_string(b->size()) +
                                       " bytes, expected " + std::to_string(want));
      }
    }
    return Status::Ok();
  }

  // Handles one event; accepted fragments of the current version go to
  // `frags`.
  Status Handle(Event& e, std::vector<dist::Fragment>* frags) {
    auto& c = e.conn;
    switch (e.kind) {
      case Event::kConnected:
        conns.push_back(c);
        return Status::Ok();
      case Event::kClosed:
        Drop(c, e.why);
        return Status::Ok();
      case Event::kMessage:
        break;
    }
    if (c->closed) return Status::Ok();
    if (e.msg.has_hello()) {
      if (!c->welcomed) Welcome(c, e.msg.hello());
      return Status::Ok();
    }
    if (!c->welcomed) {
      Drop(c, "sent a message before Hello");
      return Status::Ok();
    }
    if (e.msg.has_stop()) {
      Drop(c, "stopped: " + e.msg.stop().reason());
      return Status::Ok();
    }
    if (!e.msg.has_fragment()) return Status::Ok();
    dist::Fragment& f = *e.msg.mutable_fragment();
    if (f.version() < stats.updates) {
      ++stats.fragments_stale;
      spdlog::info("learner: dropped a stale fragment of worker {} (version {}, current {})",
                   c->index, f.version(), stats.updates);
      return Status::Ok();
    }
    Status st =
        f.version() > stats.updates
            ? Status::InvalidArgument("fragment of future version " + std::to_string(f.version()))
            : CheckFragment(f);
    if (st.ok()) {
      pb::NormalizerState ns;
      policy->normalizer().ToProto(&ns);
      st = MergeNormalizerState(f.norm_delta(), &ns);
      if (st.ok()) st = policy->normalizer().FromProto(ns);
    }
    if (!st.ok()) {
      ++stats.fragments_rejected;
      spdlog::warn("learner: rejected a fragment of worker {}: {}", c->index, st.message());
      return Status::Ok();
    }
    frags->push_back(std::move(f));
    return Status::Ok();
  }

  // Waits for K() fragments of the current version (fewer when fewer
  // workers are alive); the first update of a run also waits until
  // opt.workers workers have joined. *stopped (and Ok) when stopped.
  Status Gather(bool first, std::vector<dist::Fragment>* frags, bool* stopped) {
    *stopped = false;
    const double t0 = NowS();
    double alone_since = LiveWorkers() == 0 ? t0 : -1.0;
    for (;;) {
      const int live = LiveWorkers();
      if ((!first || live >= opt.workers) &&
          int(frags->size()) >= std::min(K(), std::max(1, live))) {
        return Status::Ok();
      }
      if (opt.stop != nullptr && opt.stop->load()) {
        *stopped = true;
        return Status::Ok();
      }
      if (first && live < opt.workers && NowS() - t0 > opt.worker_timeout_s) {
        return Status::Unavailable("learner: " + std::to_string(live) + " of " +
                                   std::to_string(opt.workers) + " worker(s) joined within " +
                                   std::to_string(opt.worker_timeout_s) + " s (port " +
                                   std::to_string(port) + ")");
      }
      Event e;
      if (Pop(&e, 0.25)) NAVSAFE_RETURN_IF_ERROR(Handle(e, frags));
      if (LiveWorkers() > 0) {
        alone_since = -1.0;
      } else if (alone_since < 0) {
        alone_since = NowS();
      } else if (NowS() - alone_since > opt.worker_timeout_s) {
        return Status::Unavailable("learner: no rollout worker for " +
                                   std::to_string(opt.worker_timeout_s) + " s (port " +
                                   std::to_string(port) + ")");
      }
    }
  }

  // Concatenates the fragments along the env axis into buf.
  Status Assemble(const std::vector<dist::Fragment>& frags) {
    const int T = opt.agent.ppo().rollout_steps(), D = layout.size;
    int N = 0;
    for (const auto& f : frags) N += f.envs();
    buf.Resize(T, N, D);
    int off = 0;
    std::vector<float> obs, act, lp, val, rew, boot, last;
    std::vector<uint8_t> term, trunc, valid;
    for (const auto& f : frags) {
      const int n = f.envs();
      const size_t m = size_t(T) * n;
      obs.resize(m * D);
      act.resize(m * 2);
      lp.resize(m);
      val.resize(m);
      rew.resize(m);
      boot.resize(m);
      last.resize(n);
      term.resize(m);
      trunc.resize(m);
      valid.resize(m);
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.obs(), m * D, "obs", obs.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.actions(), m * 2, "actions", act.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.logp(), m, "logp", lp.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.values(), m, "values", val.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.rewards(), m, "rewards", rew.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.bootstrap(), m, "bootstrap", boot.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToFloats(f.last_values(), n, "last_values", last.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToBytes(f.terminated(), m, "terminated", term.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToBytes(f.truncated(), m, "truncated", trunc.data()));
      NAVSAFE_RETURN_IF_ERROR(wire::ToBytes(f.valid(), m, "valid", valid.data()));
      for (int t = 0; t < T; ++t) {
        for (int i = 0; i < n; ++i) {
          const size_t s = size_t(t) * n + i, k = buf.index(t, off + i);
          std::copy_n(obs.data() + s * D, D, buf.obs_row(k));
          buf.actions[2 * k] = act[2 * s];
          buf.actions[2 * k + 1] = act[2 * s + 1];
          buf.logp[k] = lp[s];
          buf.values[k] = val[s];
          buf.rewards[k] = rew[s];
          buf.bootstrap[k] = boot[s];
          buf.terminated[k] = term[s];
          buf.truncated[k] = trunc[s];
          buf.valid[k] = valid[s];
        }
      }
      for (int i = 0; i < n; ++i) buf.last_values[size_t(off + i)] = last[i];
      off += n;
    }
    return Status::Ok();
  }

  void FillLog(const std::vector<dist::Fragment>& frags, UpdateLog* log) {
    RolloutTally tally;
    RewardTerms& sum = tally.sum;
    for (const auto& f : frags) {
      tally.steps += double(f.steps()) * f.envs();
      sum.arrival += f.sum_arrival();
      sum.collision += f.sum_collision();
      sum.progress += f.sum_progress();
      sum.static_zone += f.sum_static_zone();
      sum.dynamic_zone += f.sum_dynamic_zone();
      sum.near_obstacle += f.sum_near_obstacle();
      sum.total += f.sum_total();
      tally.speed += f.sum_speed();
      log->invalid_transitions += f.invalid();
      log->rejected_obs += f.rejected_obs();
      for (const auto& e : f.episodes()) {
        ++log->episodes;
        tally.AddEpisode(static_cast<Outcome>(e.outcome()), e.truncated(), e.episode_return(),
                         e.steps());
      }
    }
    tally.Finish(log);
  }

  void ToCheckpoint(pb::Checkpoint* c) const {
    PolicyToCheckpoint(*policy, c);
    *c->mutable_env() = model->cfg;
    AdamToCheckpoint(updater->adam(), c);
    c->set_env_steps(stats.env_steps);
    c->set_updates(stats.updates);
    c->set_episodes(episodes);
    const Rng::State st = rng.GetState();
    auto* r = c->mutable_rng();
    r->clear_s();
    for (uint64_t s : st.s) r->add_s(s);
    r->set_spare_normal(st.spare);
    r->set_spare_valid(st.has_spare);
    c->set_curriculum_stage(curriculum->stage());
    c->set_num_humans(curriculum->num_humans());
  }

  Status Save(const std::string& name) const {
    if (opt.out_dir.empty()) return Status::Ok();
    pb::Checkpoint c;
    ToCheckpoint(&c);
    return WriteCheckpointFile(opt.out_dir + "/" + name, c);
  }

  Status Resume(const std::string& path) {
    pb::Checkpoint c;
    NAVSAFE_RETURN_IF_ERROR(ReadCheckpointFile(path, &c));
    TrainingState ts;
    NAVSAFE_RETURN_IF_ERROR(
        RestoreTraining(c, path, opt.agent, model->cfg, policy.get(), &updater->adam(), &ts));
    rng.SetState(ts.rng);
    stats.env_steps = ts.env_steps;
    stats.updates = ts.updates;
    episodes = ts.episodes;
    curriculum->SetStage(ts.curriculum_stage);
    return Status::Ok();
  }

  Status Init() {
    NAVSAFE_RETURN_IF_ERROR(ValidateAgentConfig(opt.agent, "agent config"));
    if (opt.workers < 1) {
      return Status::InvalidArgument("learner: --workers " + std::to_string(opt.workers) +
                                     " must be ≥ 1");
    }
    if (opt.fragments_per_update < 0) {
      return Status::InvalidArgument("learner: --fragments-per-update must be ≥ 1");
    }
    if (opt.agent.ppo().num_envs() % K() != 0) {
      return Status::InvalidArgument(
          "learner: ppo.num_envs " + std::to_string(opt.agent.ppo().num_envs()) +
          " is not a multiple of the fragments per update (" + std::to_string(K()) + ")");
    }
    model = std::make_shared<Model>();
    NAVSAFE_RETURN_IF_ERROR(BuildModel(opt.env, opt.env_source, model.get()));
    // BuildModel resolved a relative map file against env_source; the
    // workers get it absolute (their working directory may differ).
    if (!model->cfg.world().map_yaml().empty()) {
      model->cfg.mutable_world()->set_map_yaml(
          std::filesystem::absolute(model->cfg.world().map_yaml()).lexically_normal().string());
    }
    layout = MakeObsLayout(*model);
    par = std::make_unique<Parallel2>(opt.agent.trainer().threads() == 2);
    policy = std::make_unique<Policy>(opt.agent, layout);
    policy->Init(opt.agent.trainer().seed());
    policy->SetParallel(par.get());
    updater = std::make_unique<PpoUpdater>(opt.agent.ppo(), &policy->net(), par.get());
    curriculum =
        std::make_unique<Curriculum>(model->cfg.curriculum(), model->cfg.scenario().num_humans());
    rng.Seed(MixSeed(opt.agent.trainer().seed(), 0x6c6561726e6572ULL));
    if (!opt.resume.empty()) NAVSAFE_RETURN_IF_ERROR(Resume(opt.resume));
    if (!opt.out_dir.empty()) {
      NAVSAFE_RETURN_IF_ERROR(MakeOutDir(opt.out_dir));
      log_file.open(opt.out_dir + "/train_log.jsonl", std::ios::app);
      if (!log_file) return Status::IoError(opt.out_dir + "/train_log.jsonl: cannot open");
      std::string text;
      google::protobuf::TextFormat::PrintToString(opt.agent, &text);
      std::ofstream(opt.out_dir + "/agent_config.pbtxt") << text;
      google::protobuf::TextFormat::PrintToString(model->cfg, &text);
      std::ofstream(opt.out_dir + "/env_config.pbtxt") << text;
    }
    NAVSAFE_RETURN_IF_ERROR(wire::Listen(opt.bind, opt.port, &listen_fd, &port));
    if (!opt.port_file.empty()) NAVSAFE_RETURN_IF_ERROR(wire::WritePortFile(opt.port_file, port));
    acceptor = std::thread([this] { AcceptLoop(); });
    spdlog::info("learner: listening on {}:{} ({} fragment(s) per update, {} env(s) each)",
                 opt.bind, port, K(), opt.agent.ppo().num_envs() / K());
    return Status::Ok();
  }

  Status Update(bool first, int64_t* stale_before) {
    std::vector<dist::Fragment> frags;
    bool stopped = false;
    const double t0 = NowS();
    NAVSAFE_RETURN_IF_ERROR(Gather(first, &frags, &stopped));
    if (stopped) return Status::Ok();
    const double t1 = NowS();
    NAVSAFE_RETURN_IF_ERROR(Assemble(frags));
    UpdateLog log;
    FillLog(frags, &log);
    for (const auto& f : frags) {
      for (const auto& e : f.episodes()) {
        ++episodes;
        curriculum->Record(static_cast<Outcome>(e.outcome()), e.episode_return());
      }
    }
    const pb::PpoConfig& p = opt.agent.ppo();
    ComputeGae(p.gamma(), p.gae_lambda(), &buf);
    const PpoSchedule sched =
        ScheduleAt(p, double(stats.env_steps) / double(std::max<int64_t>(1, total)));
    log.ppo = updater->Update(buf, sched.learning_rate, &rng, sched.log_std_cap);
    const double t2 = NowS();
    ++stats.updates;
    stats.env_steps += buf.size();
    stats.fragments_used += int64_t(frags.size());
    for (float v : buf.values) {
      if (!std::isfinite(v)) return Status::Internal("non-finite value estimate (diverged)");
    }
    const auto ls = policy->net().log_std();
    if (!std::isfinite(ls[0]) || !std::isfinite(ls[1])) {
      return Status::Internal("non-finite log_std after the update (diverged)");
    }
    log.update = stats.updates;
    log.env_steps = stats.env_steps;
    log.rollout_s = t1 - t0;
    log.learn_s = t2 - t1;
    log.elapsed_s = t2 - start_s;
    log.steps_per_s = buf.size() / std::max(1e-9, t2 - t0);
    const double rate = double(stats.env_steps - steps_at_start) / std::max(1e-9, log.elapsed_s);
    log.eta_s = double(std::max<int64_t>(0, total - stats.env_steps)) / std::max(1e-9, rate);
    log.stage = curriculum->stage();
    log.num_humans = curriculum->num_humans();
    log.log_std[0] = ls[0];
    log.log_std[1] = ls[1];
    const int64_t stale = stats.fragments_stale - *stale_before;
    *stale_before = stats.fragments_stale;
    // The new version goes out before the log is written: the workers wait.
    const dist::Message w = WeightsMessage();
    for (const auto& c : conns) {
      if (c->welcomed) SendTo(c, w);
    }
    if (log_file.is_open()) {
      std::string j = log.ToJson();
      j.pop_back();  // the closing brace
      j += ",\"fragments\":" + std::to_string(frags.size()) +
           ",\"stale_fragments\":" + std::to_string(stale) +
           ",\"workers\":" + std::to_string(LiveWorkers()) + ",\"envs\":" + std::to_string(buf.N) +
           "}";
      log_file << j << "\n";
      log_file.flush();
    }
    const pb::TrainerConfig& tc = opt.agent.trainer();
    if (opt.progress && tc.print_every_updates() > 0 &&
        stats.updates % tc.print_every_updates() == 0) {
      std::fprintf(stderr,
                   "[%s learn] %lld/%lld steps | %.0f steps/s | %d frag(s) (%lld stale) from %d "
                   "worker(s) | succ %.2f coll %.2f | stage %d | kl %.4f | ETA %s\n",
                   VariantName(opt.agent.variant()), (long long)stats.env_steps, (long long)total,
                   log.steps_per_s, int(frags.size()), (long long)stale, LiveWorkers(),
                   log.success_rate, log.collision_rate, log.stage, log.ppo.approx_kl,
                   Hms(log.eta_s).c_str());
    }
    if (tc.checkpoint_every_updates() > 0 && stats.updates % tc.checkpoint_every_updates() == 0) {
      NAVSAFE_RETURN_IF_ERROR(Save("latest.ckpt"));
    }
    if (tc.checkpoint_keep_every() > 0 && stats.updates % tc.checkpoint_keep_every() == 0) {
      char name[64];
      std::snprintf(name, sizeof(name), "ckpt_%08lld.ckpt", static_cast<long long>(stats.updates));
      NAVSAFE_RETURN_IF_ERROR(Save(name));
    }
    return Status::Ok();
  }

  Status Run(int64_t total_steps) {
    total = total_steps > 0 ? total_steps : opt.agent.trainer().total_steps();
    start_s = NowS();
    steps_at_start = stats.env_steps;
    int64_t stale_before = stats.fragments_stale;
    Status st;
    while (stats.env_steps < total) {
      if (opt.stop != nullptr && opt.stop->load()) break;
      st = Update(stats.env_steps == steps_at_start, &stale_before);
      if (!st.ok()) break;
    }
    dist::Message bye;
    const bool signalled = opt.stop != nullptr && opt.stop->load();
    bye.mutable_stop()->set_reason(!st.ok()    ? "learner error: " + st.message()
                                   : signalled ? "learner stopped"
                                               : "training finished");
    for (const auto& c : conns) {
      if (c->welcomed) SendTo(c, bye);
    }
    if (!st.ok()) {
      Shutdown();
      return st;
    }
    NAVSAFE_RETURN_IF_ERROR(Save("latest.ckpt"));
    if (stats.env_steps >= total) NAVSAFE_RETURN_IF_ERROR(Save("final.ckpt"));
    // Let the workers read Stop before the connections go.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    Shutdown();
    return Status::Ok();
  }
};

Learner::Learner(const LearnerOptions& opt) : impl_(std::make_unique<Impl>(opt)) {}
Learner::~Learner() = default;
Status Learner::Init() { return impl_->Init(); }
int Learner::port() const { return impl_->port; }
Status Learner::Run(int64_t total_steps) { return impl_->Run(total_steps); }
const LearnerStats& Learner::stats() const { return impl_->stats; }

}  // namespace agent
}  // namespace navsafe
