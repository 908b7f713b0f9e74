#include "navsafe/agent/dds_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/parallel.h"
#include "navsafe/agent/policy.h"
#include "navsafe/client/client.h"
#include "navsafe/common/model.h"
#include "navsafe/common/rng.h"

namespace navsafe {
namespace agent {

namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct EndedEpisode {
  std::string server_id;
  uint32_t env_id = 0;
  uint64_t episode_id = 0;
  msg::Outcome outcome = msg::OUTCOME_RUNNING;
  double episode_return = 0;
  uint32_t steps = 0;
  double sim_time_s = 0;
};

// Episode ends handed over from the DDS thread.
struct EventQueue {
  std::mutex mu;
  std::vector<EndedEpisode> ended;
  std::set<std::pair<std::string, uint32_t>> attached;
};

}  // namespace

Status RunPolicyOverDds(const pb::Checkpoint& ckpt, const DdsRunOptions& opt, DdsRunResult* out) {
  *out = DdsRunResult();
  EventQueue events;  // outlives the client (declared first)
  client::ClientOptions co;
  co.dds = opt.dds;
  co.apply_environment = false;
  co.shm = opt.shm;
  co.client_id = opt.client_id;
  co.subscribe_events = true;
  std::unique_ptr<client::Client> c;
  NAVSAFE_RETURN_IF_ERROR(client::Client::Create(co, &c));
  c->SetEpisodeCallback([&events](const msg::EpisodeEvent& e) {
    if (e.kind() != msg::EPISODE_END) return;
    std::lock_guard<std::mutex> l(events.mu);
    if (events.attached.count({e.server_id().c_str(), e.env_id()}) == 0) return;
    EndedEpisode x;
    x.server_id = e.server_id().c_str();
    x.env_id = e.env_id();
    x.episode_id = e.episode_id();
    x.outcome = e.outcome();
    x.episode_return = e.episode_return();
    x.steps = e.steps();
    x.sim_time_s = e.sim_time_s();
    events.ended.push_back(x);
  });
  struct Unhook {
    client::Client* c;
    ~Unhook() { c->SetEpisodeCallback(nullptr); }
  } unhook{c.get()};

  // Servers.
  std::vector<client::ServerInfo> servers;
  if (!opt.server_ids.empty()) {
    for (const std::string& id : opt.server_ids) {
      NAVSAFE_RETURN_IF_ERROR(c->WaitForServer(id, opt.discovery_timeout_s));
      client::ServerInfo si;
      c->Server(id, &si);
      servers.push_back(si);
    }
  } else {
    NAVSAFE_RETURN_IF_ERROR(
        c->WaitForServers(std::max(1, opt.num_servers), opt.discovery_timeout_s));
    servers = c->Servers();
  }
  std::unique_ptr<Policy> policy;
  Status st = MakePolicyFromCheckpoint(ckpt, servers[0].layout, &policy);
  if (!st.ok()) {
    return Status::InvalidArgument("the checkpoint does not fit server '" + servers[0].server_id +
                                   "': " + st.message());
  }
  Parallel2 par(opt.threads == 2);
  policy->SetParallel(&par);
  policy->set_deterministic_action(opt.action);
  const ActionBox box = ActionBoxFrom(ckpt.env().robot());
  std::vector<client::EnvRef> refs;
  std::map<std::string, bool> auto_reset;
  // The policy's env, as a server would play it (BuildModel fills the class
  // table and the curriculum), for the fingerprint comparison.
  Model policy_env;
  const Status built = BuildModel(ckpt.env(), "the checkpoint's env", &policy_env);
  for (const client::ServerInfo& si : servers) {
    const msg::ServerStatus& s = si.status;
    // Another env than the policy's is allowed (a policy may be run where it
    // was not trained) but never silent: the fields that differ are logged.
    if (built.ok()) {
      const Status fit = c->CheckEnvConfig(si, policy_env.cfg, opt.discovery_timeout_s);
      if (!fit.ok()) spdlog::warn("run: {}; the policy runs there as it is", fit.message());
    }
    if (s.v_min_mps() != box.v_min_mps || s.v_max_mps() != box.v_max_mps ||
        s.w_min_radps() != box.w_min_radps || s.w_max_radps() != box.w_max_radps) {
      spdlog::warn(
          "run: server '{}' has another action box than the policy's env; the policy's "
          "actions are clamped by the server",
          si.server_id);
    }
    const int want = int(ckpt.env().observation().zone_model());
    if (s.observation_zone_model() != want) {
      return Status::InvalidArgument(
          "server '" + si.server_id + "' observes zone model " +
          std::to_string(s.observation_zone_model()) + " but the policy was trained on " +
          std::to_string(want) +
          " (observation.zone_model): start the server with the policy's env, "
          "navsafe-server --env-config <policy>.env_config.pbtxt");
    }
    auto_reset[si.server_id] = s.auto_reset();
    for (uint32_t e = 0; e < s.num_envs(); ++e) refs.push_back({si.server_id, int(e)});
  }
  {
    std::lock_guard<std::mutex> l(events.mu);
    for (const auto& r : refs) events.attached.insert({r.server_id, uint32_t(r.env_id)});
  }
  client::AttachOptions ao;
  ao.batched = false;
  ao.takeover = opt.takeover;
  ao.reset = opt.reset;
  ao.timeout_s = opt.discovery_timeout_s;
  NAVSAFE_RETURN_IF_ERROR(c->Attach(refs, ao));
  const int n = c->num_slots();
  out->envs = n;
  spdlog::info("run: {} env(s) on {} server(s), {} policy, {}", n, servers.size(),
               opt.deterministic ? "deterministic" : "stochastic",
               opt.reset ? "resetting envs" : "following the servers' episodes");

  Rng rng(opt.seed);
  std::vector<uint64_t> seq(size_t(n), 0);
  std::vector<Action> last_action(static_cast<size_t>(n));
  std::vector<bool> has_action(size_t(n), false), warned(size_t(n), false),
      owned(size_t(n), opt.reset);
  std::vector<uint64_t> claimed_episode(size_t(n), ~uint64_t(0));
  std::vector<int> foreign_checks(size_t(n), 0);
  // Episodes this process acted in, per slot (the newest few): only their
  // ends count (the event topic also delivers the history of earlier ones).
  std::vector<std::vector<uint64_t>> acted(static_cast<size_t>(n));
  std::map<std::pair<std::string, uint32_t>, int> slot_of;
  for (int s = 0; s < n; ++s)
    slot_of[{c->slot_env(s).server_id, uint32_t(c->slot_env(s).env_id)}] = s;
  std::vector<uint64_t> batch_ep;
  std::vector<int> batch;
  std::vector<float> batch_obs, row;
  std::vector<Action> acts;
  double sum_return = 0, sum_steps = 0, sum_goal_time = 0;
  double last_obs_s = NowS(), next_owner_check_s = 0;
  int wait_slot = -1;
  auto stopped = [&] { return opt.stop != nullptr && opt.stop->load(); };
  while (!stopped()) {
    // 1. Fresh observations of every env, acted on in one batch.
    batch.clear();
    batch_ep.clear();
    batch_obs.clear();
    for (int s = 0; s < n; ++s) {
      msg::StepHeader h;
      const double wait = (s == wait_slot && batch.empty()) ? 0.005 : 0.0;
      if (!c->WaitObservation(s, wait, &seq[size_t(s)], &h, &row).ok()) continue;
      last_obs_s = NowS();
      if (h.done()) {
        // Standalone: a server without auto-reset waits for us.
        if (opt.reset && !auto_reset[c->slot_env(s).server_id]) {
          client::ResetSpec spec;
          Status rs = c->Reset({s}, spec, 10.0);
          if (!rs.ok()) spdlog::warn("run: reset of slot {} failed: {}", s, rs.ToString());
        }
        continue;
      }
      batch.push_back(s);
      batch_ep.push_back(h.episode_id());
      batch_obs.insert(batch_obs.end(), row.begin(), row.end());
    }
    wait_slot = -1;
    if (!batch.empty()) {
      const int m = int(batch.size());
      acts.resize(size_t(m));
      policy->Act(batch_obs.data(), m, opt.deterministic, &rng, box, acts.data(), nullptr);
      for (int k = 0; k < m; ++k) {
        const int s = batch[size_t(k)];
        st = c->SendAction(s, acts[size_t(k)]);
        if (!st.ok()) {
          spdlog::warn("run: action for slot {} failed: {}", s, st.ToString());
          continue;
        }
        last_action[size_t(s)] = acts[size_t(k)];
        auto& eps = acted[size_t(s)];
        if (eps.empty() || eps.back() != batch_ep[size_t(k)]) {
          eps.push_back(batch_ep[size_t(k)]);
          if (eps.size() > 4) eps.erase(eps.begin());
        }
        has_action[size_t(s)] = true;
        ++out->actions;
      }
      wait_slot = batch[0];
    } else if (wait_slot < 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }

    // 2. Episodes that ended.
    std::vector<EndedEpisode> ended;
    {
      std::lock_guard<std::mutex> l(events.mu);
      ended.swap(events.ended);
    }
    for (const EndedEpisode& e : ended) {
      auto it = slot_of.find({e.server_id, e.env_id});
      if (it == slot_of.end()) continue;
      const auto& eps = acted[size_t(it->second)];
      if (std::find(eps.begin(), eps.end(), e.episode_id) == eps.end()) continue;
      ++out->episodes;
      switch (e.outcome) {
        case msg::OUTCOME_SUCCESS:
          ++out->success;
          sum_goal_time += e.sim_time_s;
          break;
        case msg::OUTCOME_COLLISION:
          ++out->collision;
          break;
        case msg::OUTCOME_TIMEOUT:
          ++out->timeout;
          break;
        default:
          ++out->other;
          break;
      }
      sum_return += e.episode_return;
      sum_steps += e.steps;
      if (opt.print_episodes) {
        std::printf("episode %d: %s env %u: outcome %d after %u steps (%.1f s), return %.3f\n",
                    out->episodes, e.server_id.c_str(), e.env_id, int(e.outcome), e.steps,
                    e.sim_time_s, e.episode_return);
        std::fflush(stdout);
      }
    }
    if (opt.episodes > 0 && out->episodes >= opt.episodes) {
      out->stop_reason = "episodes done";
      break;
    }
    if (opt.idle_timeout_s > 0 && NowS() - last_obs_s > opt.idle_timeout_s) {
      out->stop_reason = "no observation for " + std::to_string(opt.idle_timeout_s) + " s";
      break;
    }

    // 3. Envs another client owns (from the heartbeats, once a second).
    if (NowS() < next_owner_check_s) continue;
    next_owner_check_s = NowS() + 1.0;
    for (int s = 0; s < n; ++s) {
      const client::EnvRef& ref = c->slot_env(s);
      client::ServerInfo si;
      if (!c->Server(ref.server_id, &si) || size_t(ref.env_id) >= si.status.envs().size()) continue;
      const msg::EnvStatus& es = si.status.envs()[size_t(ref.env_id)];
      const std::string owner = es.owner().c_str();
      const bool mine = owner == c->client_id();
      owned[size_t(s)] = mine;
      const bool active = es.phase() == msg::PHASE_RUNNING || es.phase() == msg::PHASE_PAUSED;
      if (mine || !active || (owner.empty() && es.phase() == msg::PHASE_RUNNING)) {
        foreign_checks[size_t(s)] = 0;
        continue;
      }
      // Two heartbeats in a row: one may predate this process's own reset.
      if (++foreign_checks[size_t(s)] < 2) continue;
      if (!opt.takeover) {
        if (!warned[size_t(s)]) {
          spdlog::warn(
              "run: env {} of '{}' is {} (owner '{}'): its server ignores this policy's "
              "actions (--takeover claims it)",
              ref.env_id, ref.server_id, es.phase() == msg::PHASE_PAUSED ? "paused" : "running",
              owner);
          warned[size_t(s)] = true;
        }
        continue;
      }
      if (claimed_episode[size_t(s)] == es.episode_id()) continue;
      msg::Control ctl;
      ctl.command(msg::CONTROL_RESUME);
      ctl.env_ids({uint32_t(ref.env_id)});
      ctl.takeover(true);
      ctl.batched(false);
      Status cs = c->SendControl(ref.server_id, ctl, 5.0);
      if (!cs.ok()) {
        spdlog::warn("run: claiming env {} of '{}' failed: {}", ref.env_id, ref.server_id,
                     cs.ToString());
        continue;
      }
      claimed_episode[size_t(s)] = es.episode_id();
      owned[size_t(s)] = true;
      ++out->claimed;
      // The action the server dropped as foreign, again.
      if (has_action[size_t(s)]) c->SendAction(s, last_action[size_t(s)]);
    }
  }
  if (out->stop_reason.empty()) out->stop_reason = stopped() ? "stopped" : "done";
  if (out->episodes > 0) {
    out->mean_return = sum_return / out->episodes;
    out->mean_steps = sum_steps / out->episodes;
  }
  if (out->success > 0) out->mean_time_to_goal_s = sum_goal_time / out->success;
  // Hand back what this process took.
  std::vector<int> mine;
  for (int s = 0; s < n; ++s) {
    if (owned[size_t(s)]) mine.push_back(s);
  }
  if (!mine.empty()) {
    Status rs = c->Release(mine, 3.0);
    if (!rs.ok()) spdlog::warn("run: releasing the envs failed: {}", rs.ToString());
  }
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
