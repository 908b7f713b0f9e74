// RoundEngine: the service's round logic, free of any transport. It owns the
// K envs (an EnvHost) and everything that decides what happens to them: the
// owners and their controls (ownership checks, takeover), the lockstep
// rounds (which envs are ready, action timeouts and their policies), the
// real-time ticks (latest command, stale commands), the handshake that holds
// a first observation until its requester can receive it, lost clients
// (with their grace period), the shared-memory channel's one holder, and the
// episode events. It knows no DDS entity, sample, participant or thread:
// transports are adapters (RoundTransport) that decode what arrives into
// ActionIn / ControlRequest once, call the engine, and publish what it hands
// them. navsafe-server's DDS adapter is SimServer (sim_server.cpp).
//
// A round: PeerLost/PeerAlive for participant news, Control for each
// control, Offer for each action, then FinishRound, which runs the timeouts
// or the tick, steps the ready envs on the StepPool and publishes. Time comes
// from the clock given at construction (monotonic ns), so tests drive it.
//
// Thread-safety: not thread-safe. One thread at a time calls everything (the
// adapter serialises rounds); RoundTransport calls come from that thread.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/server/env_host.h"
#include "navsafe/server/step_pool.h"

namespace navsafe {
namespace server {

// An action as every transport decodes it: which env, answering which
// (episode, step), from whom.
struct ActionIn {
  uint32_t env = 0;
  uint64_t episode = 0;
  uint32_t step = 0;
  Action a;
  PeerId sender{};
};

// A control as every transport decodes it (the fields of msg::Control that
// the round logic reads; the transport answers retries itself).
struct ControlRequest {
  msg::ControlCommand command = msg::CONTROL_RESET;
  PeerId sender{};
  std::string client_id;
  std::vector<uint32_t> env_ids;  // empty: all envs
  bool takeover = false;          // take envs another client owns
  bool keep_owner = false;        // RESET: schedule the next episode, keep the owner
  bool batched = false;           // RESET/RESUME: rows on the batch topics
  bool channel = false;           // RESET/RESUME: and through the shared-memory channel
  ResetRequest reset;             // RESET: what to start
  int32_t stage = 0;              // SET_STAGE
};

// The engine's answer to one control.
struct ControlResult {
  bool ok = true;
  std::string error;           // names the env / field when !ok
  std::vector<uint32_t> envs;  // the envs the control applied to
  uint64_t channel_epoch = 0;  // the channel grant used (0: none)
};

enum class TimeoutPolicy { kHold, kStop, kAbort };
enum class LostPolicy { kPause, kReset };

// The round logic's settings (from ServerConfig; see server.proto for each
// field's meaning and default).
struct EngineOptions {
  bool realtime = false;
  double realtime_rate_hz = 0.0;  // 0: 1 / dt_s
  bool realtime_autostart = true;
  double action_timeout_s = 0.0;  // lockstep; <= 0: never
  TimeoutPolicy timeout_policy = TimeoutPolicy::kHold;
  double command_timeout_s = 0.5;  // real time: a command older than this → stop
  LostPolicy lost_policy = LostPolicy::kPause;
  double client_lost_grace_s = 2.0;  // <= 0: a reported loss applies at once
  double match_wait_s = 5.0;         // longest hold of a first observation
  bool allow_takeover = true;
  int threads = 1;  // stepping threads
};

// What the engine needs from a transport. Calls come from the engine's
// thread, inside the engine's calls.
class RoundTransport {
 public:
  virtual ~RoundTransport() = default;
  // Before env `env` steps, resets or aborts into `o` (cleared): the
  // transport may ask for world states (o->want_world).
  virtual void PrepareOutput(int env, EnvOutput* o) = 0;
  // Sends `o` (rows and events in EnvOutput's order) of env `env`; may
  // buffer until Flush. `o` is cleared by the engine afterwards.
  virtual void Publish(int env, EnvOutput& o) = 0;
  // Whether `peer` would receive env `env`'s next observation now (DDS: its
  // reader of the env's topic has matched). While not, a first observation
  // is held, at most match_wait_s.
  virtual bool CanReach(int env, bool batched, const PeerId& peer) = 0;
  // Sends what Publish buffered (the end of a round's part).
  virtual void Flush() = 0;
  // The stepped envs of a round are about to be published, in this order;
  // after each, SteppedEnvPublished (a transport may send in pieces).
  virtual void BeginSteppedPublish(const std::vector<int>& envs) { (void)envs; }
  virtual void SteppedEnvPublished(int env) { (void)env; }
  // A shared-memory channel for `peer`: a fresh grant's epoch (> 0), or 0
  // when there is none to give. Revoke ends the current one.
  virtual uint64_t GrantChannel(const PeerId& peer) {
    (void)peer;
    return 0;
  }
  virtual void RevokeChannel(const char* why) { (void)why; }
  // Whether the transport keeps state of `peer` (its replies) that its loss
  // should drop, and the drop.
  virtual bool KnowsPeer(const PeerId& peer) {
    (void)peer;
    return false;
  }
  virtual void ForgetPeer(const PeerId& peer) { (void)peer; }
};

struct EngineCounters {
  uint64_t clients_lost = 0;   // owners whose envs were paused or reset
  uint64_t takeovers = 0;      // envs taken from another live owner
  uint64_t lost_deferred = 0;  // reported losses of peers that were alive
};

class RoundEngine {
 public:
  using Clock = std::function<int64_t()>;  // monotonic ns
  // `transport` must outlive the engine. `clock` defaults to steady_clock.
  RoundEngine(std::shared_ptr<const Model> model, const HostOptions& host, const EngineOptions& opt,
              RoundTransport* transport, Clock clock = nullptr);
  RoundEngine(const RoundEngine&) = delete;
  RoundEngine& operator=(const RoundEngine&) = delete;

  // Builds the envs. Call once before anything else.
  Status Init();
  // Starts serving: real time sets the tick clock and, with autostart,
  // starts every env's episode (published and flushed).
  Status Start();

  // ----- one round, in this order
  // A participant reported gone: its envs go after client_lost_grace_s
  // unless it shows life (PeerAlive, any action or control) before.
  void PeerLost(const PeerId& p);
  void PeerAlive(const PeerId& p);
  // Applies one control (ownership and takeover rules, then the command).
  ControlResult Control(const ControlRequest& c);
  // Classifies one action (EnvHost::Offer); an accepted lockstep action
  // makes its env ready for this round.
  ActionVerdict Offer(const ActionIn& a);
  // Releases held first observations whose peer can now receive them
  // (call when the transport's matches changed).
  void RecheckHeld();
  // Timeouts (lockstep) or the tick (real time), the stepping of the ready
  // envs, publication and flushes, held observations, due losses.
  void FinishRound();

  // When FinishRound next has work without any input (>= now).
  int64_t NextDeadline(int64_t now) const;
  // Ends running and paused episodes (OUTCOME_ABORTED, published; held
  // observations first). Returns how many ended. The caller flushes.
  int Shutdown();

  // ----- state for status reports
  const EnvHost& host() const { return *host_; }
  int num_envs() const { return host_->num_envs(); }
  bool on_channel(int i) const { return channel_[size_t(i)] != 0; }
  // The current channel grant (0: none) and its holder.
  uint64_t channel_epoch() const { return channel_epoch_; }
  const PeerId& channel_holder() const { return channel_holder_; }
  bool held(int i) const { return held_[size_t(i)]; }
  const EngineCounters& counters() const { return counters_; }
  const EngineOptions& options() const { return opt_; }
  // Real time: the tick rate [Hz] (0 before Start or in lockstep).
  double tick_hz() const { return tick_ns_ > 0 ? 1e9 / double(tick_ns_) : 0.0; }

 private:
  bool Owns(const PeerId& p) const;
  void HandleLost(const PeerId& p);
  void ApplyDueLosses(int64_t now);
  bool ChannelFor(const PeerId& peer);
  void EndChannel(const char* why);
  void Prepare(int i);
  // Publishes env i's output, after an older held one; with a gate, holds
  // it until `*gate` can receive it (lockstep).
  void Emit(int i, const PeerId* gate, int64_t now);
  void Publish(int i, EnvOutput& o, int64_t now);
  void CheckHeld(int64_t now, bool force);
  void CheckTimeouts(int64_t now);
  void Tick(int64_t now);
  void MakeReady(int i, msg::ActionSource src);
  void StepReady();
  ControlResult Fail(std::string error) const;

  EngineOptions opt_;
  RoundTransport* transport_;
  Clock clock_;
  std::shared_ptr<const Model> model_;
  std::unique_ptr<EnvHost> host_;
  std::unique_ptr<StepPool> pool_;

  // Per env.
  std::vector<EnvOutput> out_;
  std::vector<EnvOutput> held_out_;  // a first observation waiting for its reader
  std::vector<bool> held_;
  std::vector<PeerId> held_peer_;
  std::vector<int64_t> held_deadline_;
  std::vector<int64_t> published_ns_;  // lockstep: when the obs to answer went out (0: none)
  std::vector<int64_t> command_ns_;    // real time: when the latest command arrived
  std::vector<bool> stale_counted_;    // real time: its staleness is counted
  std::vector<uint8_t> channel_;       // its rows go through the channel
  std::vector<bool> is_ready_;
  std::vector<int> ready_;
  std::vector<msg::ActionSource> ready_source_;

  int64_t tick_ns_ = 0;
  int64_t next_tick_ns_ = 0;
  std::map<PeerId, int64_t> pending_lost_;  // reported gone: when the loss applies
  uint64_t channel_epoch_ = 0;
  PeerId channel_holder_{};
  EngineCounters counters_;
  uint64_t log_timeout_ = 0;
};

}  // namespace server
}  // namespace navsafe
