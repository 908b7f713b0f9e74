#include "navsafe/server/round_engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

namespace navsafe {
namespace server {

namespace {

constexpr int64_t kNsPerS = 1000000000;

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The peer as logs name it (the format of dds::PrefixToString).
std::string PeerName(const PeerId& p) {
  std::string s;
  char b[4];
  for (size_t i = 0; i < p.size(); ++i) {
    std::snprintf(b, sizeof(b), i == 0 ? "%02x" : ".%02x", p[i]);
    s += b;
  }
  return s;
}

// Log budget of one kind of repeated warning: the first 20, then one in 1000.
bool LogBudget(uint64_t* n) {
  const uint64_t k = (*n)++;
  return k < 20 || k % 1000 == 0;
}

const char* TimeoutPolicyName(TimeoutPolicy p) {
  switch (p) {
    case TimeoutPolicy::kHold:
      return "TIMEOUT_HOLD";
    case TimeoutPolicy::kStop:
      return "TIMEOUT_STOP";
    case TimeoutPolicy::kAbort:
      return "TIMEOUT_ABORT";
  }
  return "?";
}

}  // namespace

RoundEngine::RoundEngine(std::shared_ptr<const Model> model, const HostOptions& host,
                         const EngineOptions& opt, RoundTransport* transport, Clock clock)
    : opt_(opt),
      transport_(transport),
      clock_(clock ? std::move(clock) : Clock(SteadyNs)),
      model_(std::move(model)) {
  HostOptions ho = host;
  ho.realtime = opt.realtime;
  host_ = std::make_unique<EnvHost>(model_, ho);
}

Status RoundEngine::Init() {
  NAVSAFE_RETURN_IF_ERROR(host_->Init());
  const int k = host_->num_envs();
  pool_ = std::make_unique<StepPool>(std::max(1, std::min(opt_.threads, k)));
  out_.resize(size_t(k));
  held_out_.resize(size_t(k));
  held_.assign(size_t(k), false);
  held_peer_.assign(size_t(k), PeerId{});
  held_deadline_.assign(size_t(k), 0);
  published_ns_.assign(size_t(k), 0);
  command_ns_.assign(size_t(k), 0);
  stale_counted_.assign(size_t(k), false);
  channel_.assign(size_t(k), 0);
  is_ready_.assign(size_t(k), false);
  return Status::Ok();
}

Status RoundEngine::Start() {
  if (!opt_.realtime) return Status::Ok();
  const int64_t now = clock_();
  const double hz =
      opt_.realtime_rate_hz > 0.0 ? opt_.realtime_rate_hz : 1.0 / model_->cfg.world().dt_s();
  tick_ns_ = std::max<int64_t>(SecondsToNs(1.0 / hz), 100000);
  next_tick_ns_ = now + tick_ns_;
  if (!opt_.realtime_autostart) return Status::Ok();
  for (int i = 0; i < host_->num_envs(); ++i) {
    Prepare(i);
    NAVSAFE_RETURN_IF_ERROR(host_->Reset(i, ResetRequest(), &out_[size_t(i)]));
    Emit(i, nullptr, now);
  }
  transport_->Flush();
  return Status::Ok();
}

// ---------------------------------------------------------------- peers --

bool RoundEngine::Owns(const PeerId& p) const {
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (host_->owner(i).set && host_->owner(i).prefix == p) return true;
  }
  return channel_epoch_ != 0 && channel_holder_ == p;
}

void RoundEngine::PeerLost(const PeerId& p) {
  const bool owner = Owns(p);
  if (!owner && !transport_->KnowsPeer(p)) return;
  // Without authentication any process may take a live client's identity
  // (over DDS: its GUID prefix); when such a participant leaves, the
  // transport reports the identity gone. The real owner shows life at least
  // every second: wait for that before dropping it.
  if (opt_.client_lost_grace_s <= 0.0) {
    HandleLost(p);
    transport_->ForgetPeer(p);
    return;
  }
  if (pending_lost_.emplace(p, clock_() + SecondsToNs(opt_.client_lost_grace_s)).second) {
    spdlog::info("participant {} reported gone; {} in {} s unless it shows life", PeerName(p),
                 owner ? "its envs go" : "its replies are forgotten", opt_.client_lost_grace_s);
  }
}

void RoundEngine::PeerAlive(const PeerId& p) {
  if (pending_lost_.erase(p) == 0) return;
  ++counters_.lost_deferred;
  spdlog::warn(
      "participant {} was reported gone but is alive (another participant with its GUID "
      "prefix left?): it keeps its envs",
      PeerName(p));
}

void RoundEngine::HandleLost(const PeerId& p) {
  bool owned = false;
  const int64_t now = clock_();
  const bool reset = opt_.lost_policy == LostPolicy::kReset;
  for (int i = 0; i < host_->num_envs(); ++i) {
    const Owner& o = host_->owner(i);
    if (!o.set || o.prefix != p) continue;
    owned = true;
    channel_[size_t(i)] = 0;
    spdlog::warn("env {}: client '{}' lost; {}", i, o.client_id, reset ? "resetting" : "pausing");
    if (held_[size_t(i)]) {
      held_[size_t(i)] = false;
      Publish(i, held_out_[size_t(i)], now);
    }
    if (reset) {
      Prepare(i);
      host_->Abort(i, &out_[size_t(i)]);
      host_->ClearOwner(i);
      Emit(i, nullptr, now);
    } else {
      host_->Pause(i);
      host_->ClearOwner(i);
    }
    published_ns_[size_t(i)] = 0;
  }
  if (owned) ++counters_.clients_lost;
  if (channel_epoch_ != 0 && channel_holder_ == p) EndChannel("its client was lost");
}

void RoundEngine::ApplyDueLosses(int64_t now) {
  for (auto it = pending_lost_.begin(); it != pending_lost_.end();) {
    if (it->second > now) {
      ++it;
      continue;
    }
    const PeerId p = it->first;
    it = pending_lost_.erase(it);
    HandleLost(p);
    transport_->ForgetPeer(p);
  }
}

// -------------------------------------------------------------- channel --

bool RoundEngine::ChannelFor(const PeerId& peer) {
  if (channel_epoch_ != 0 && channel_holder_ == peer) return true;
  if (channel_epoch_ != 0) {
    // One client at a time: the holder keeps it while it drives envs
    // through it.
    for (int i = 0; i < host_->num_envs(); ++i) {
      if (channel_[size_t(i)] && host_->owner(i).set && host_->owner(i).prefix == channel_holder_)
        return false;
    }
  }
  const uint64_t epoch = transport_->GrantChannel(peer);
  if (epoch == 0) return false;
  channel_epoch_ = epoch;
  channel_holder_ = peer;
  return true;
}

void RoundEngine::EndChannel(const char* why) {
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (host_->owner(i).set && host_->owner(i).prefix == channel_holder_) channel_[size_t(i)] = 0;
  }
  transport_->RevokeChannel(why);
  channel_epoch_ = 0;
  channel_holder_ = PeerId{};
}

// -------------------------------------------------------------- control --

ControlResult RoundEngine::Fail(std::string error) const {
  ControlResult r;
  r.ok = false;
  r.error = std::move(error);
  return r;
}

ControlResult RoundEngine::Control(const ControlRequest& c) {
  const int k = host_->num_envs();
  ControlResult res;
  std::vector<uint32_t>& envs = res.envs;
  if (c.env_ids.empty()) {
    for (int i = 0; i < k; ++i) envs.push_back(uint32_t(i));
  } else {
    std::vector<bool> seen(size_t(k), false);
    for (uint32_t e : c.env_ids) {
      if (e >= uint32_t(k)) {
        return Fail("env id " + std::to_string(e) + " is out of [0, " + std::to_string(k) + ")");
      }
      if (seen[e]) return Fail("env id " + std::to_string(e) + " is listed twice");
      seen[e] = true;
      envs.push_back(e);
    }
  }
  const bool owned_cmd = c.command == msg::CONTROL_RESET || c.command == msg::CONTROL_PAUSE ||
                         c.command == msg::CONTROL_RESUME || c.command == msg::CONTROL_RELEASE;
  // A scheduling reset leaves the owner in place: it may start the next
  // episode of an env someone else drives, but not cut a running one short.
  const bool keep_owner = c.command == msg::CONTROL_RESET && c.keep_owner;
  if (keep_owner && !c.takeover) {
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != c.sender && host_->phase(int(e)) == msg::PHASE_RUNNING) {
        return Fail("env " + std::to_string(e) + " is running an episode of client '" +
                    o.client_id + "' (a keep_owner reset waits for its end, or set takeover)");
      }
    }
  } else if (owned_cmd && !c.takeover) {
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != c.sender) {
        return Fail("env " + std::to_string(e) + " is owned by client '" + o.client_id +
                    "' (set takeover to take it)");
      }
    }
  }
  // Takeover is never silent: refused where the config forbids it, else
  // logged and counted per env taken from another live owner. Without
  // authentication any peer may set the flag (docs/deployment.md).
  if (c.takeover && (owned_cmd || keep_owner)) {
    std::vector<uint32_t> taken;
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != c.sender &&
          (!keep_owner || host_->phase(int(e)) == msg::PHASE_RUNNING))
        taken.push_back(e);
    }
    if (!taken.empty() && !opt_.allow_takeover) {
      return Fail("env " + std::to_string(taken[0]) + " is owned by client '" +
                  host_->owner(int(taken[0])).client_id +
                  "' and this server refuses takeover (allow_takeover: false)");
    }
    for (uint32_t e : taken) {
      ++counters_.takeovers;
      spdlog::warn("env {}: takeover by client '{}' ({}) from client '{}' ({}), command {}", e,
                   c.client_id, PeerName(c.sender), host_->owner(int(e)).client_id,
                   PeerName(host_->owner(int(e)).prefix), int(c.command));
    }
  }
  const int64_t now = clock_();
  Owner owner;
  owner.set = true;
  owner.prefix = c.sender;
  owner.client_id = c.client_id;
  switch (c.command) {
    case msg::CONTROL_RESET: {
      ResetRequest r = c.reset;
      Status st = host_->PrepareReset(&r);
      if (!st.ok()) return Fail(st.message());
      const bool channel = !keep_owner && c.batched && c.channel && ChannelFor(c.sender);
      std::string errors;
      for (uint32_t e : envs) {
        const int i = int(e);
        if (held_[e]) {
          held_[e] = false;
          Publish(i, held_out_[e], now);
        }
        if (!keep_owner) {
          host_->SetOwner(i, owner);
          host_->SetBatched(i, c.batched);
          channel_[e] = channel;
        }
        Prepare(i);
        st = host_->Reset(i, r, &out_[e]);
        if (!st.ok()) errors += "env " + std::to_string(i) + ": " + st.message() + "; ";
        // The first observation waits for whoever drives the env: the
        // sender, or under keep_owner the owner (none: nobody to wait for).
        const Owner& drv = host_->owner(i);
        Emit(i, !keep_owner ? &c.sender : (drv.set ? &drv.prefix : nullptr), now);
      }
      res.ok = errors.empty();
      res.error = errors;
      res.channel_epoch = channel ? channel_epoch_ : 0;
      return res;
    }
    case msg::CONTROL_PAUSE:
      for (uint32_t e : envs) {
        host_->Pause(int(e));
        published_ns_[e] = 0;
      }
      return res;
    case msg::CONTROL_RESUME: {
      const bool channel = c.batched && c.channel && ChannelFor(c.sender);
      for (uint32_t e : envs) {
        const int i = int(e);
        host_->SetOwner(i, owner);
        host_->SetBatched(i, c.batched);
        channel_[e] = channel;
        Prepare(i);
        if (host_->Resume(i, &out_[e])) Emit(i, &c.sender, now);
      }
      res.channel_epoch = channel ? channel_epoch_ : 0;
      return res;
    }
    case msg::CONTROL_SET_STAGE: {
      // The stage of the envs listed (empty: all): each must be the
      // sender's or nobody's; another client's curriculum is its own.
      for (uint32_t e : envs) {
        const Owner& o = host_->owner(int(e));
        if (o.set && o.prefix != c.sender) {
          return Fail("env " + std::to_string(e) + " is owned by client '" + o.client_id +
                      "': only its owner sets its curriculum stage");
        }
      }
      Status st = host_->SetStage(c.stage, envs);
      if (!st.ok()) {
        res.ok = false;
        res.error = st.message();
      }
      return res;
    }
    case msg::CONTROL_RELEASE:
      for (uint32_t e : envs) {
        host_->ClearOwner(int(e));
        host_->Pause(int(e));
        published_ns_[e] = 0;
        channel_[e] = 0;
      }
      return res;
    default:
      break;
  }
  return Fail("unknown command " + std::to_string(int(c.command)));
}

// -------------------------------------------------------------- actions --

ActionVerdict RoundEngine::Offer(const ActionIn& in) {
  if (!pending_lost_.empty()) PeerAlive(in.sender);
  const ActionVerdict v = host_->Offer(int(in.env), in.episode, in.step, in.a, in.sender);
  if (v != ActionVerdict::kAccepted) {
    spdlog::debug("action for env {} (episode {}, step {}) dropped: {}", in.env, in.episode,
                  in.step, VerdictName(v));
    return v;
  }
  if (opt_.realtime) {
    command_ns_[in.env] = clock_();
    stale_counted_[in.env] = false;
    return v;
  }
  if (!is_ready_[in.env]) MakeReady(int(in.env), msg::ACTION_CLIENT);
  return v;
}

void RoundEngine::MakeReady(int i, msg::ActionSource src) {
  is_ready_[size_t(i)] = true;
  ready_.push_back(i);
  ready_source_.push_back(src);
}

// --------------------------------------------------------------- output --

void RoundEngine::Prepare(int i) {
  EnvOutput& o = out_[size_t(i)];
  o.Clear();
  o.want_world = false;
  transport_->PrepareOutput(i, &o);
}

void RoundEngine::Emit(int i, const PeerId* gate, int64_t now) {
  EnvOutput& o = out_[size_t(i)];
  if (o.rows == 0 && !o.has_end && !o.has_start) return;
  if (held_[size_t(i)]) {
    // An older held output goes first, whatever its peer's state.
    Publish(i, held_out_[size_t(i)], now);
    held_[size_t(i)] = false;
  }
  if (gate != nullptr && !opt_.realtime && !transport_->CanReach(i, host_->batched(i), *gate)) {
    // Handshake: the requester cannot receive yet; publishing now would
    // lose this first observation (the topics keep no history).
    o.Own();  // held past this round: no pointers into the env
    std::swap(out_[size_t(i)], held_out_[size_t(i)]);
    out_[size_t(i)].Clear();
    held_[size_t(i)] = true;
    held_peer_[size_t(i)] = *gate;
    held_deadline_[size_t(i)] = now + SecondsToNs(opt_.match_wait_s);
    return;
  }
  Publish(i, o, now);
}

void RoundEngine::Publish(int i, EnvOutput& o, int64_t now) {
  transport_->Publish(i, o);
  o.Clear();
  // The observation to answer is out: the lockstep timeout clock starts.
  published_ns_[size_t(i)] = host_->phase(i) == msg::PHASE_RUNNING ? now : 0;
}

void RoundEngine::RecheckHeld() { CheckHeld(clock_(), false); }

void RoundEngine::CheckHeld(int64_t now, bool force) {
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (!held_[size_t(i)]) continue;
    const bool reach = transport_->CanReach(i, host_->batched(i), held_peer_[size_t(i)]);
    if (!reach && !force && now < held_deadline_[size_t(i)]) continue;
    if (!reach && !force) {
      spdlog::warn("env {}: the requester's reader ({}) did not match within {} s; publishing", i,
                   PeerName(held_peer_[size_t(i)]), opt_.match_wait_s);
    }
    held_[size_t(i)] = false;
    Publish(i, held_out_[size_t(i)], now);
  }
}

// --------------------------------------------------------------- rounds --

void RoundEngine::CheckTimeouts(int64_t now) {
  const double t = opt_.action_timeout_s;
  if (t <= 0.0) return;
  const int64_t tn = SecondsToNs(t);
  for (int i = 0; i < host_->num_envs(); ++i) {
    const size_t u = size_t(i);
    if (published_ns_[u] == 0 || is_ready_[u] || held_[u]) continue;
    if (host_->phase(i) != msg::PHASE_RUNNING || host_->has_pending(i)) continue;
    if (now - published_ns_[u] < tn) continue;
    host_->CountTimeout(i);
    if (LogBudget(&log_timeout_)) {
      spdlog::warn(
          "env {}: no action for step {} of episode {} within {} s; policy {} ({} "
          "timeout(s) so far)",
          i, host_->step(i), host_->episode_id(i), t, TimeoutPolicyName(opt_.timeout_policy),
          host_->counters().action_timeouts);
    }
    published_ns_[u] = 0;
    switch (opt_.timeout_policy) {
      case TimeoutPolicy::kHold:
        MakeReady(i, msg::ACTION_HOLD);
        break;
      case TimeoutPolicy::kStop:
        MakeReady(i, msg::ACTION_STOP);
        break;
      case TimeoutPolicy::kAbort: {
        Prepare(i);
        host_->Abort(i, &out_[u]);
        if (host_->options().auto_reset) {
          Status st = host_->Reset(i, ResetRequest(), &out_[u]);
          if (!st.ok()) spdlog::error("env {}: reset after timeout failed: {}", i, st.ToString());
        }
        Emit(i, nullptr, now);
        break;
      }
    }
  }
}

void RoundEngine::Tick(int64_t now) {
  const int64_t stale = SecondsToNs(opt_.command_timeout_s);
  for (int i = 0; i < host_->num_envs(); ++i) {
    const size_t u = size_t(i);
    if (host_->phase(i) != msg::PHASE_RUNNING || is_ready_[u]) continue;
    msg::ActionSource src = msg::ACTION_STOP;
    if (host_->has_command(i)) {
      if (now - command_ns_[u] <= stale) {
        src = msg::ACTION_LATEST;
      } else if (!stale_counted_[u]) {
        host_->CountTimeout(i);  // once per command that went stale
        stale_counted_[u] = true;
      }
    }
    MakeReady(i, src);
  }
}

void RoundEngine::StepReady() {
  if (ready_.empty()) return;
  for (int i : ready_) {
    Prepare(i);
    // Every env steps once and is published before it steps again: its
    // rows can point into the env (one copy fewer).
    out_[size_t(i)].borrow = true;
  }
  pool_->Run(static_cast<int>(ready_.size()), [this](int k) {
    const int i = ready_[size_t(k)];
    host_->Step(i, ready_source_[size_t(k)], &out_[size_t(i)]);
  });
  // Rows are published only after every env of the round has stepped (a
  // transport that writes into memory the client reads would stall the
  // steps in between: performance.md).
  const int64_t now = clock_();
  transport_->BeginSteppedPublish(ready_);
  for (int i : ready_) {
    Emit(i, nullptr, now);
    is_ready_[size_t(i)] = false;
    transport_->SteppedEnvPublished(i);
  }
  ready_.clear();
  ready_source_.clear();
}

void RoundEngine::FinishRound() {
  int64_t now = clock_();
  if (opt_.realtime) {
    if (tick_ns_ > 0 && now >= next_tick_ns_) {
      Tick(now);
      next_tick_ns_ += tick_ns_;
      if (next_tick_ns_ < now) next_tick_ns_ = now + tick_ns_;  // overrun: skip, never burst
    }
  } else {
    CheckTimeouts(now);
  }
  StepReady();
  transport_->Flush();
  now = clock_();
  CheckHeld(now, false);
  transport_->Flush();
  if (!pending_lost_.empty()) {
    ApplyDueLosses(now);
    transport_->Flush();
  }
}

int64_t RoundEngine::NextDeadline(int64_t now) const {
  int64_t d = now + 3600 * kNsPerS;
  if (opt_.realtime && tick_ns_ > 0) d = std::min(d, next_tick_ns_);
  const double t = opt_.action_timeout_s;
  if (!opt_.realtime && t > 0.0) {
    const int64_t tn = SecondsToNs(t);
    // A round on another thread may publish an observation while the
    // caller sleeps: its timeout cannot end before now + t.
    d = std::min(d, now + tn);
    for (int i = 0; i < host_->num_envs(); ++i) {
      if (published_ns_[size_t(i)] != 0 && host_->phase(i) == msg::PHASE_RUNNING &&
          !held_[size_t(i)]) {
        d = std::min(d, published_ns_[size_t(i)] + tn);
      }
    }
  }
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (held_[size_t(i)]) d = std::min(d, held_deadline_[size_t(i)]);
  }
  for (const auto& [p, when] : pending_lost_) d = std::min(d, when);
  return std::max(d, now);
}

int RoundEngine::Shutdown() {
  const int64_t now = clock_();
  CheckHeld(now, true);
  int ended = 0;
  for (int i = 0; i < host_->num_envs(); ++i) {
    const msg::EnvPhase ph = host_->phase(i);
    if (ph != msg::PHASE_RUNNING && ph != msg::PHASE_PAUSED) continue;
    Prepare(i);
    host_->Abort(i, &out_[size_t(i)]);
    Publish(i, out_[size_t(i)], now);
    ++ended;
  }
  return ended;
}

}  // namespace server
}  // namespace navsafe
