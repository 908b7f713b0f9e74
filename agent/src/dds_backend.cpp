#include "navsafe/agent/dds_backend.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <thread>

#include "navsafe/client/client.h"
#include "navsafe/common/env_fingerprint.h"
#include "navsafe/common/observation.h"

namespace navsafe {
namespace agent {

namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

RewardTerms ToTerms(const msg::RewardTerms& r) {
  RewardTerms t;
  t.arrival = r.arrival();
  t.collision = r.collision();
  t.progress = r.progress();
  t.static_zone = r.static_zone();
  t.dynamic_zone = r.dynamic_zone();
  t.near_obstacle = r.near_obstacle();
  t.total = r.total();
  return t;
}

// `st` with `prefix` in front of its message (same code).
Status WithContext(const Status& st, const std::string& prefix) {
  const std::string m = prefix + st.message();
  switch (st.code()) {
    case Status::kOk:
      return st;
    case Status::kInvalidArgument:
      return Status::InvalidArgument(m);
    case Status::kNotFound:
      return Status::NotFound(m);
    case Status::kIoError:
      return Status::IoError(m);
    case Status::kCorrupt:
      return Status::Corrupt(m);
    case Status::kUnavailable:
      return Status::Unavailable(m);
    default:
      return Status::Internal(m);
  }
}

// Why server `si` cannot serve the learner's env (empty: it can): another
// mode, or another env config (ServerStatus.env_fingerprint; the fields
// that differ come from Client::CheckEnvConfig where an error is reported).
std::string Incompatible(const client::ServerInfo& si, const Model& m) {
  if (si.status.mode() != msg::MODE_LOCKSTEP) return "is not in lockstep mode";
  if (si.status.env_fingerprint() != EnvFingerprint(m.cfg)) {
    return "plays another env config than the learner's (fingerprint " +
           FingerprintToString(si.status.env_fingerprint()) + ", the learner's " +
           FingerprintToString(EnvFingerprint(m.cfg)) +
           "): start it with the learner's env (navsafe-agent env-config)";
  }
  return "";
}

}  // namespace

const char* DdsSeedingName(DdsSeeding s) {
  return s == DdsSeeding::kBackend ? "backend" : "server";
}

Status ParseDdsSeeding(const std::string& name, DdsSeeding* out) {
  if (name == "backend") {
    *out = DdsSeeding::kBackend;
  } else if (name == "server") {
    *out = DdsSeeding::kServerStream;
  } else {
    return Status::InvalidArgument("seeding '" + name + "': expected backend or server");
  }
  return Status::Ok();
}

Status ResolveDdsOptions(const std::string& domain_flag, const std::string& partition_flag,
                         const std::string& transport_flag, dds::DdsOptions* out) {
  dds::DdsOptions o;
  NAVSAFE_RETURN_IF_ERROR(dds::ApplyEnvironment(&o));
  if (!domain_flag.empty()) {
    char* end = nullptr;
    const long d = std::strtol(domain_flag.c_str(), &end, 10);
    if (*end != '\0' || d < 0 || d > 232) {
      return Status::InvalidArgument("--domain '" + domain_flag +
                                     "': expected an integer in [0, 232]");
    }
    o.domain_id = int(d);
  }
  if (!partition_flag.empty()) o.partition = partition_flag;
  if (!transport_flag.empty()) {
    Status st = dds::ParseTransport(transport_flag, &o.transport);
    if (!st.ok()) return Status::InvalidArgument("--transport: " + st.message());
  }
  NAVSAFE_RETURN_IF_ERROR(dds::ValidateDdsOptions(o));
  *out = o;
  return Status::Ok();
}

// ------------------------------------------------------------------ Impl --

// The envs of one server: one Client, a contiguous range of slots.
struct Group {
  std::string server_id;
  uint64_t instance = 0;  // the instance the slots were attached to
  bool auto_reset = true;
  std::unique_ptr<client::Client> client;
  std::vector<int> env_ids;  // server env id of slot first + k
  int first = 0;
  bool attached = false;
  bool in_batch = true;
  bool sent = false;      // actions sent in this step
  bool left_now = false;  // left the batch in this step
  double left_at_s = 0.0;
  int n() const { return int(env_ids.size()); }
};

class DdsBackend::Impl {
 public:
  DdsBackendOptions opt;
  std::shared_ptr<const Model> model;
  ObsLayout layout;
  ActionBox box;
  std::string id_prefix;
  int client_counter = 0;
  std::unique_ptr<client::Client> disco;  // discovery only (no envs)
  std::vector<Group> groups;
  int N = 0, D = 0;
  std::vector<float> obs, final_obs;
  std::vector<EnvStepResult> results;
  std::vector<uint64_t> started;  // kBackend: episodes started per slot
  int num_humans = 7;
  int stage = 0;
  bool stage_set = false;
  Status pending;  // deferred error, returned by the next Step/Reset
  double next_poll_s = 0.0;
  DdsBackendStats stats;

  Status NewClient(std::unique_ptr<client::Client>* out) {
    client::ClientOptions co;
    co.dds = opt.dds;
    co.apply_environment = false;
    co.shm = opt.shm;
    co.client_id = id_prefix + "-" + std::to_string(client_counter++);
    return client::Client::Create(co, out);
  }

  // The reset spec for `locals` (slot indices within g); kBackend draws
  // (and consumes) the slots' next episode seeds.
  client::ResetSpec Spec(const Group& g, const std::vector<int>& locals) {
    client::ResetSpec s;
    if (opt.seeding == DdsSeeding::kServerStream) {
      s.source = msg::RESET_STREAM;
      return s;
    }
    s.source = msg::RESET_SEED;
    s.num_humans = num_humans;
    for (int k : locals) {
      const int j = g.first + k;
      s.seeds.push_back(EpisodeSeed(opt.stream, opt.base_seed, started[j] * uint64_t(N) + j));
      ++started[j];
    }
    return s;
  }

  void CopyObs(const Group& g, int k) {
    std::memcpy(obs.data() + size_t(g.first + k) * D, g.client->obs() + size_t(k) * D,
                sizeof(float) * D);
  }

  Status Attach(Group& g) {
    std::vector<client::EnvRef> refs;
    std::vector<int> all;
    for (int k = 0; k < g.n(); ++k) {
      refs.push_back({g.server_id, g.env_ids[k]});
      all.push_back(k);
    }
    client::AttachOptions ao;
    ao.batched = true;
    ao.takeover = opt.takeover;
    ao.reset = true;
    ao.timeout_s = opt.attach_timeout_s;
    ao.reset_spec = Spec(g, all);
    Status st = g.client->Attach(refs, ao);
    if (!st.ok()) return st;
    client::ServerInfo si;
    if (g.client->Server(g.server_id, &si)) {
      g.instance = si.instance;
      g.auto_reset = si.status.auto_reset();
    }
    if (g.client->obs_dim() != D) {
      return Status::InvalidArgument("server '" + g.server_id + "' sends observations of " +
                                     std::to_string(g.client->obs_dim()) + " floats, expected " +
                                     std::to_string(D));
    }
    for (int k = 0; k < g.n(); ++k) CopyObs(g, k);
    g.attached = true;
    return Status::Ok();
  }

  Status ResetLocals(Group& g, const std::vector<int>& locals) {
    if (locals.empty()) return Status::Ok();
    NAVSAFE_RETURN_IF_ERROR(g.client->Reset(locals, Spec(g, locals), opt.control_timeout_s));
    for (int k : locals) CopyObs(g, k);
    return Status::Ok();
  }

  std::vector<int> AllLocals(const Group& g) const {
    std::vector<int> v(size_t(g.n()));
    for (int k = 0; k < g.n(); ++k) v[size_t(k)] = k;
    return v;
  }

  // Takes the step's rows of g into the slots; episode ends restart per
  // the seeding (a failure there takes g out of the batch).
  void Harvest(Group& g) {
    const config::RewardVariant variant = model->cfg.reward().variant();
    std::vector<int> ended;
    for (int k = 0; k < g.n(); ++k) {
      const int j = g.first + k;
      const client::SlotResult& r = g.client->result(k);
      const msg::StepHeader& h = r.episode_ended ? r.final_header : r.header;
      EnvStepResult& R = results[size_t(j)];
      R.reward = ToTerms(h.reward());
      R.done = r.episode_ended;
      R.truncated = r.episode_ended && h.truncated();
      R.outcome = r.episode_ended ? static_cast<Outcome>(int(h.outcome())) : Outcome::kRunning;
      R.valid = h.action_source() == msg::ACTION_CLIENT && !h.action_rejected();
      R.applied_v_mps = h.applied_v_mps();
      R.applied_w_radps = h.applied_w_radps();
      if (!R.valid) {
        ++stats.substituted_actions;
        ++stats.invalid_transitions;
      }
      if (opt.check_reward_variant && pending.ok()) {
        const bool sz = h.reward().static_zone() != 0.0;
        const bool dz = h.reward().dynamic_zone() != 0.0;
        if ((sz && variant != config::REWARD_STATIC) || (dz && variant != config::REWARD_DYNAMIC)) {
          pending = Status::InvalidArgument(
              "server '" + g.server_id + "' computes the " + (sz ? "static-zone" : "dynamic-zone") +
              " reward term, but this run's reward variant is " +
              config::RewardVariant_Name(variant) +
              ": start the servers with the variant's env config (navsafe-agent env-config)");
        }
      }
      CopyObs(g, k);
      if (r.episode_ended) {
        std::memcpy(final_obs.data() + size_t(j) * D, g.client->final_obs(k), sizeof(float) * D);
        ended.push_back(k);
      }
    }
    if (ended.empty()) return;
    if (opt.seeding == DdsSeeding::kBackend || !g.auto_reset) {
      Status st = ResetLocals(g, ended);
      if (st.ok()) {
        stats.reseeds += opt.seeding == DdsSeeding::kBackend ? int64_t(ended.size()) : 0;
      } else {
        Leave(g, "restarting finished episodes failed: " + st.message(), /*harvested=*/true);
      }
    }
  }

  // Takes g out of the batch. Before its rows were taken (`harvested`
  // false) the step produced nothing: reward 0, invalid; either way every
  // slot's episode ends here as aborted (truncated: the learner bootstraps
  // from the observation it holds).
  void Leave(Group& g, const std::string& why, bool harvested) {
    g.in_batch = false;
    g.left_now = true;
    g.left_at_s = NowS();
    ++stats.server_losses;
    spdlog::warn(
        "dds backend: server '{}' left the batch ({}); its {} env(s) are out until it "
        "returns",
        g.server_id, why, g.n());
    for (int k = 0; k < g.n(); ++k) {
      const int j = g.first + k;
      EnvStepResult& R = results[size_t(j)];
      if (harvested && R.done) continue;  // a real end, already reported
      if (!harvested) {
        R = EnvStepResult();
        R.valid = false;
        ++stats.invalid_transitions;
      }
      R.done = true;
      R.truncated = true;
      R.outcome = Outcome::kAborted;
      std::memcpy(final_obs.data() + size_t(j) * D, obs.data() + size_t(j) * D, sizeof(float) * D);
    }
  }

  void Idle(const Group& g) {
    for (int k = 0; k < g.n(); ++k) {
      EnvStepResult& R = results[size_t(g.first + k)];
      R = EnvStepResult();
      R.valid = false;
      ++stats.invalid_transitions;
    }
  }

  void Rejoined(Group& g, const char* how) {
    g.in_batch = true;
    ++stats.rejoins;
    for (int k = 0; k < g.n(); ++k) {
      CopyObs(g, k);
      // Left in this same step: its (aborted) end stays reported.
      if (g.left_now) continue;
      EnvStepResult& R = results[size_t(g.first + k)];
      R = EnvStepResult();
      R.valid = false;
    }
    spdlog::info("dds backend: server '{}' is back in the batch ({}), {} env(s)", g.server_id, how,
                 g.n());
  }

  Status SendStage(Group& g) {
    return g.client->SetStage(g.server_id, stage, opt.control_timeout_s);
  }

  bool InShare(int env_id) const { return env_id % opt.share_count == opt.share_index; }

  // Looks for the departed servers.
  void Poll() {
    for (Group& g : groups) {
      if (g.in_batch) continue;
      client::ServerInfo si;
      const bool known = disco->Server(g.server_id, &si);
      const bool running = known && si.alive && si.status.state() == msg::SERVER_RUNNING;
      if (running && si.instance == g.instance) {
        // Slow, not dead: its answer to the missed step may be in by now.
        if (!g.client->AwaitStep(0.0).ok()) continue;
        std::vector<int> ended;
        for (int k = 0; k < g.n(); ++k) {
          if (g.client->result(k).episode_ended) ended.push_back(k);
        }
        if (opt.seeding == DdsSeeding::kBackend || !g.auto_reset) {
          if (!ResetLocals(g, ended).ok()) continue;
        }
        Rejoined(g, "answered late");
      } else if (running) {
        // Restarted under the same id.
        if (opt.seeding == DdsSeeding::kServerStream && stage_set && !SendStage(g).ok()) continue;
        Status st = g.client->Recover(opt.control_timeout_s);
        if (!st.ok()) {
          spdlog::warn("dds backend: re-attaching server '{}' failed: {}", g.server_id,
                       st.ToString());
          continue;
        }
        g.instance = si.instance;
        g.auto_reset = si.status.auto_reset();
        if (opt.seeding == DdsSeeding::kBackend && !ResetLocals(g, AllLocals(g)).ok()) continue;
        Rejoined(g, "restarted");
      } else if (NowS() - g.left_at_s >= opt.rebind_after_s) {
        Rebind(g);
      }
    }
  }

  // Moves g's slots to a running server that no group uses.
  void Rebind(Group& g) {
    std::set<std::string> used;
    for (const Group& o : groups) used.insert(o.server_id);
    for (const client::ServerInfo& si : disco->Servers()) {
      if (used.count(si.server_id) != 0 || !Incompatible(si, *model).empty()) continue;
      std::vector<int> envs;
      for (int e = 0; e < int(si.status.num_envs()) && int(envs.size()) < g.n(); ++e) {
        if (InShare(e)) envs.push_back(e);
      }
      if (int(envs.size()) < g.n()) continue;
      Group ng;
      ng.server_id = si.server_id;
      ng.env_ids = envs;
      ng.first = g.first;
      if (!NewClient(&ng.client).ok()) return;
      if (opt.seeding == DdsSeeding::kServerStream && stage_set && !SendStage(ng).ok()) continue;
      Status st = Attach(ng);
      if (!st.ok()) {
        spdlog::warn("dds backend: taking over server '{}' failed: {}", si.server_id,
                     st.ToString());
        continue;
      }
      spdlog::info("dds backend: server '{}' takes over the {} slot(s) of '{}'", si.server_id,
                   g.n(), g.server_id);
      ++stats.rebinds;
      g = std::move(ng);
      Rejoined(g, "new server");
      return;
    }
  }
};

// --------------------------------------------------------------- backend --

DdsBackend::DdsBackend(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsBackend::~DdsBackend() = default;

Status DdsBackend::Create(const DdsBackendOptions& opt, std::shared_ptr<const Model> model,
                          std::unique_ptr<DdsBackend>* out) {
  if (!model) return Status::InvalidArgument("DdsBackend: no model");
  if (opt.server_ids.empty() && opt.num_servers < 1) {
    return Status::InvalidArgument("dds backend: --servers " + std::to_string(opt.num_servers) +
                                   " must be ≥ 1");
  }
  if (opt.share_count < 1 || opt.share_index < 0 || opt.share_index >= opt.share_count) {
    return Status::InvalidArgument("dds backend: env share " + std::to_string(opt.share_index) +
                                   "/" + std::to_string(opt.share_count) + " is invalid");
  }
  if (opt.num_envs < 0) {
    return Status::InvalidArgument("dds backend: num_envs " + std::to_string(opt.num_envs) +
                                   " is negative");
  }
  for (double t : {opt.discovery_timeout_s, opt.attach_timeout_s, opt.step_timeout_s,
                   opt.control_timeout_s, opt.rejoin_poll_s, opt.all_lost_timeout_s}) {
    if (!(t > 0.0)) return Status::InvalidArgument("dds backend: timeouts must be > 0 s");
  }
  auto m = std::make_unique<Impl>();
  m->opt = opt;
  m->model = model;
  m->layout = MakeObsLayout(*model);
  m->box = ActionBoxFrom(model->cfg.robot());
  m->D = m->layout.size;
  m->num_humans = model->cfg.scenario().num_humans();
  m->id_prefix =
      opt.client_id.empty() ? ("agent-" + dds::DeriveServerId()).substr(0, 40) : opt.client_id;
  if (m->id_prefix.size() > 40) {
    return Status::InvalidArgument("dds backend: client id '" + m->id_prefix +
                                   "' is longer than 40 characters");
  }
  NAVSAFE_RETURN_IF_ERROR(m->NewClient(&m->disco));

  // Which servers.
  std::vector<client::ServerInfo> chosen;
  if (!opt.server_ids.empty()) {
    for (const std::string& id : opt.server_ids) {
      NAVSAFE_RETURN_IF_ERROR(m->disco->WaitForServer(id, opt.discovery_timeout_s));
      client::ServerInfo si;
      m->disco->Server(id, &si);
      chosen.push_back(si);
    }
  } else {
    NAVSAFE_RETURN_IF_ERROR(m->disco->WaitForServers(opt.num_servers, opt.discovery_timeout_s));
    std::vector<client::ServerInfo> all = m->disco->Servers();
    for (int s = 0; s < opt.num_servers && s < int(all.size()); ++s) chosen.push_back(all[s]);
  }
  for (const client::ServerInfo& si : chosen) {
    const std::string why = Incompatible(si, *model);
    if (why.empty()) continue;
    if (si.status.mode() == msg::MODE_LOCKSTEP) {
      // Name the fields that differ (the server's config, fetched).
      Status st = m->disco->CheckEnvConfig(si, model->cfg, opt.control_timeout_s);
      if (!st.ok()) {
        return Status::InvalidArgument(st.message() +
                                       "; start it with the learner's env (navsafe-agent "
                                       "env-config)");
      }
    }
    return Status::InvalidArgument("server '" + si.server_id + "' " + why);
  }

  // Which envs: the share of each server, spread evenly when limited.
  std::vector<std::vector<int>> cand(chosen.size());
  size_t total = 0;
  for (size_t s = 0; s < chosen.size(); ++s) {
    for (int e = 0; e < int(chosen[s].status.num_envs()); ++e) {
      if (m->InShare(e)) cand[s].push_back(e);
    }
    total += cand[s].size();
  }
  std::vector<size_t> take(chosen.size(), 0);
  if (opt.num_envs == 0) {
    for (size_t s = 0; s < chosen.size(); ++s) take[s] = cand[s].size();
  } else {
    if (total < size_t(opt.num_envs)) {
      return Status::InvalidArgument("dds backend: " + std::to_string(opt.num_envs) +
                                     " envs wanted, the " + std::to_string(chosen.size()) +
                                     " server(s) offer " + std::to_string(total));
    }
    for (size_t picked = 0; picked < size_t(opt.num_envs);) {
      for (size_t s = 0; s < chosen.size() && picked < size_t(opt.num_envs); ++s) {
        if (take[s] < cand[s].size()) {
          ++take[s];
          ++picked;
        }
      }
    }
  }
  for (size_t s = 0; s < chosen.size(); ++s) {
    if (take[s] == 0) continue;
    Group g;
    g.server_id = chosen[s].server_id;
    g.instance = chosen[s].instance;
    g.auto_reset = chosen[s].status.auto_reset();
    g.env_ids.assign(cand[s].begin(), cand[s].begin() + long(take[s]));
    g.first = m->N;
    m->N += g.n();
    NAVSAFE_RETURN_IF_ERROR(m->NewClient(&g.client));
    m->groups.push_back(std::move(g));
  }
  if (m->N == 0) return Status::InvalidArgument("dds backend: the servers offer no env");
  m->obs.assign(size_t(m->N) * m->D, 0.0f);
  m->final_obs.assign(size_t(m->N) * m->D, 0.0f);
  m->results.assign(size_t(m->N), EnvStepResult());
  m->started.assign(size_t(m->N), 0);
  std::string desc;
  for (const Group& g : m->groups) desc += " " + g.server_id + "×" + std::to_string(g.n());
  spdlog::info("dds backend: {} env(s) on {} server(s):{} (seeding {})", m->N, m->groups.size(),
               desc, DdsSeedingName(opt.seeding));
  out->reset(new DdsBackend(std::move(m)));
  return Status::Ok();
}

int DdsBackend::num_envs() const { return impl_->N; }
const ObsLayout& DdsBackend::layout() const { return impl_->layout; }
ActionBox DdsBackend::action_box() const { return impl_->box; }
const float* DdsBackend::obs() const { return impl_->obs.data(); }
const EnvStepResult& DdsBackend::result(int i) const { return impl_->results[size_t(i)]; }
const float* DdsBackend::final_obs(int i) const {
  return impl_->final_obs.data() + size_t(i) * impl_->D;
}
int DdsBackend::num_humans() const { return impl_->num_humans; }
const DdsBackendStats& DdsBackend::stats() const { return impl_->stats; }

int DdsBackend::active_envs() const {
  int n = 0;
  for (const Group& g : impl_->groups) n += g.in_batch ? g.n() : 0;
  return n;
}

std::vector<std::pair<std::string, int>> DdsBackend::servers() const {
  std::vector<std::pair<std::string, int>> v;
  for (const Group& g : impl_->groups) v.emplace_back(g.server_id, g.n());
  return v;
}

Status DdsBackend::Reset() {
  Impl& m = *impl_;
  if (!m.pending.ok()) return m.pending;
  for (auto& r : m.results) r = EnvStepResult();
  for (Group& g : m.groups) {
    if (!g.attached) {
      Status st = m.Attach(g);
      if (!st.ok()) return WithContext(st, "attaching server '" + g.server_id + "': ");
      continue;
    }
    if (!g.in_batch) continue;
    Status st = m.ResetLocals(g, m.AllLocals(g));
    if (!st.ok()) m.Leave(g, "reset failed: " + st.message(), /*harvested=*/false);
  }
  return m.pending;
}

Status DdsBackend::Step(const Action* actions) {
  Impl& m = *impl_;
  if (!m.pending.ok()) return m.pending;
  ++m.stats.steps;
  // Actions out to every server first, then the answers in: the servers
  // step concurrently.
  for (Group& g : m.groups) {
    g.sent = false;
    g.left_now = false;
    if (!g.in_batch) continue;
    if (!g.attached) return Status::Internal("DdsBackend::Step before Reset");
    Status st = g.client->SendActions(actions + g.first);
    if (st.ok()) {
      g.sent = true;
    } else {
      m.Leave(g, st.message(), /*harvested=*/false);
    }
  }
  for (Group& g : m.groups) {
    if (!g.sent) continue;
    Status st = g.client->AwaitStep(m.opt.step_timeout_s);
    if (st.ok()) {
      m.Harvest(g);
    } else {
      m.Leave(g, st.message(), /*harvested=*/false);
    }
  }
  for (Group& g : m.groups) {
    if (!g.in_batch && !g.left_now) m.Idle(g);
  }
  auto count = [&m](bool in) {
    int k = 0;
    for (const Group& g : m.groups) k += g.in_batch == in ? 1 : 0;
    return k;
  };
  if (count(false) > 0) {
    const double now = NowS();
    if (now >= m.next_poll_s) {
      m.next_poll_s = now + m.opt.rejoin_poll_s;
      m.Poll();
    }
  }
  // Nothing left to step: wait for a server rather than spin through
  // rollouts of invalid steps.
  const double since = NowS();
  while (count(true) == 0 && m.pending.ok()) {
    if (NowS() - since > m.opt.all_lost_timeout_s) {
      return Status::Unavailable("dds backend: no server in the batch for " +
                                 std::to_string(m.opt.all_lost_timeout_s) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(int64_t(m.opt.rejoin_poll_s * 1000)));
    m.Poll();
  }
  return m.pending;
}

void DdsBackend::SetNumHumans(int n) {
  Impl& m = *impl_;
  m.num_humans = n;
  if (m.opt.seeding != DdsSeeding::kServerStream) return;
  const auto& stages = m.model->cfg.curriculum().stage_humans();
  int stage = -1;
  for (int s = 0; s < stages.size(); ++s) {
    if (stages.Get(s) == n) {
      stage = s;
      break;
    }
  }
  if (stage < 0) {
    if (m.pending.ok()) {
      m.pending = Status::InvalidArgument(
          "dds backend (seeding server): " + std::to_string(n) +
          " humans is no curriculum stage of the env config; use --seeding backend");
    }
    return;
  }
  m.stage = stage;
  m.stage_set = true;
  for (Group& g : m.groups) {
    if (!g.in_batch) continue;
    Status st = m.SendStage(g);
    if (!st.ok()) {
      spdlog::warn("dds backend: SET_STAGE {} on '{}' failed: {}", stage, g.server_id,
                   st.ToString());
    }
  }
}

}  // namespace agent
}  // namespace navsafe
