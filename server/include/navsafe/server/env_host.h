// EnvHost: the protocol state machine around K navsafe::Env — the thin
// adapter between wire samples and the simulation core. It knows episodes,
// seeds, owners, phases and the lockstep acceptance rules; it knows nothing
// of DDS entities or threads (unit-testable without a network).
//
// Seeds: RESET_STREAM gives episode k of env i the seed
// EpisodeSeed(stream, base_seed, k·K + i) and the episode id k·K + i, exactly
// as navsafe::VecEnv, so an in-process VecEnv reproduces a server's episodes.
// Every reset (whatever its source) advances k, so episode ids are unique and
// increasing per env.
//
// Thread-safety: not thread-safe. The control thread calls everything; only
// Step() may run concurrently for different env indices (it touches its own
// slot and the immutable Model).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/env.h"
#include "navsafe/common/scenario.h"
#include "navsafe/msg/protocol.h"

namespace navsafe {
namespace server {

// A peer's identity as its transport gives it (over DDS: the GUID prefix
// of its participant, the same type as PeerId).
using PeerId = std::array<uint8_t, 12>;

enum class ActionVerdict {
  kAccepted,
  kLate,       // answers an older step or episode, or the env does not take actions now
  kDuplicate,  // a second action for the step already answered
  kForeign,    // not from the env's owner (or for another server)
  kMalformed,  // env id out of range, a future step/episode, an env without episode
};
const char* VerdictName(ActionVerdict v);

struct HostOptions {
  int num_envs = 1;
  uint64_t base_seed = 1;
  SeedStream stream = SeedStream::kTraining;
  int num_humans = -1;            // -1: the config's scenario.num_humans
  bool stream_benchmark = false;  // RESET_STREAM generates benchmark scenarios
  BenchmarkSet benchmark_set;
  bool auto_reset = true;    // finished episode → next one of the stream at once
  bool realtime = false;     // latest-command acceptance rules
  std::string scenario_dir;  // RESET_SCENARIO files are looked up here
  bool state_hash = false;   // fill state_hash fields (Env::StateHash, ~2 us per step)
};

// A RESET request for one env (from a Control sample, or internal).
struct ResetRequest {
  msg::ResetSource source = msg::RESET_STREAM;
  uint64_t seed = 0;
  std::string scenario;     // RESET_SCENARIO: file name in scenario_dir
  int num_humans = -1;      // RESET_SEED / RESET_BENCHMARK; -1: current
  bool evaluation = false;  // evaluation goal radius
  uint64_t request_id = 0;
  // Pre-loaded scenario (RESET_SCENARIO): set by PrepareReset so that one
  // file is read once for many envs.
  std::shared_ptr<const Scenario> loaded;
};

// What one env produced in one round, in publication order: up to two
// observation rows (a final observation, then the next episode's first) and
// the episode events between them. Buffers are reused between rounds: the
// caller Clear()s it before each Step/Reset/Abort/Resume call.
struct EnvOutput {
  int rows = 0;
  msg::StepHeader header[2];
  std::vector<float> obs[2];
  // Set by the caller before Step/Reset: a row may point at the env's own
  // observation (view[r]) instead of a copy in obs[r]. Such a row is valid
  // until that env steps or resets, so the caller publishes it before
  // either; EnvHost copies it first when one call emits two rows.
  bool borrow = false;
  const float* view[2] = {nullptr, nullptr};
  int dim = 0;  // floats per row
  const float* row(int r) const { return view[r] != nullptr ? view[r] : obs[r].data(); }
  bool want_world = false;  // set by the caller before Step/Reset: fill world[]
  msg::WorldState world[2];
  bool has_end = false;  // after row 0
  msg::EpisodeEvent end;
  bool has_start = false;  // before the last row
  msg::EpisodeEvent start;
  void Clear() {
    rows = 0;
    has_end = false;
    has_start = false;
    borrow = false;
    view[0] = view[1] = nullptr;
  }
  // Copies borrowed rows into obs[] (before the env they point into changes).
  void Own() {
    for (int r = 0; r < rows; ++r) {
      if (view[r] == nullptr) continue;
      obs[r].assign(view[r], view[r] + dim);
      view[r] = nullptr;
    }
  }
};

// Who drives an env: the participant that reset/resumed it.
struct Owner {
  bool set = false;
  PeerId prefix{};
  std::string client_id;
};

struct HostCounters {
  uint64_t actions_received = 0;
  uint64_t actions_applied = 0;
  uint64_t actions_late = 0;
  uint64_t actions_duplicate = 0;
  uint64_t actions_foreign = 0;
  uint64_t actions_malformed = 0;
  uint64_t action_timeouts = 0;
};

class EnvHost {
 public:
  EnvHost(std::shared_ptr<const Model> model, const HostOptions& opt);

  // Builds the shared config world. Call once before anything else.
  Status Init();

  int num_envs() const { return static_cast<int>(slots_.size()); }
  const ObsLayout& layout() const { return layout_; }
  const Model& model() const { return *model_; }
  const HostOptions& options() const { return opt_; }

  // ----- per-env state (control thread)
  msg::EnvPhase phase(int i) const { return slots_[i].phase; }
  const Owner& owner(int i) const { return slots_[i].owner; }
  void SetOwner(int i, const Owner& o) { slots_[i].owner = o; }
  void ClearOwner(int i) { slots_[i].owner = Owner(); }
  bool batched(int i) const { return slots_[i].batched; }
  void SetBatched(int i, bool b) { slots_[i].batched = b; }
  uint64_t episode_id(int i) const { return slots_[i].episode_id; }
  int32_t step(int i) const { return slots_[i].env->state().step; }
  bool has_pending(int i) const { return slots_[i].has_pending; }
  const Env& env(int i) const { return *slots_[i].env; }

  // Curriculum stage: humans per episode for RESET_STREAM/RESET_SEED from
  // the next reset on, for every env, or for `envs` only (each env keeps its
  // own stage from then on: clients that share a server set their own).
  // Errors name the bad stage.
  Status SetStage(int stage);
  Status SetStage(int stage, const std::vector<uint32_t>& envs);
  int num_humans() const { return num_humans_; }
  // Humans of env i's next random episode (its own stage, else the host's).
  int num_humans(int i) const {
    return slots_[i].num_humans >= 0 ? slots_[i].num_humans : num_humans_;
  }
  int stage() const { return stage_; }

  // Checks `r` (loads a scenario file once) so that Reset() cannot fail for
  // reasons the requester could fix. Errors name the file / field.
  Status PrepareReset(ResetRequest* r) const;
  // Ends a running or paused episode (final row, OUTCOME_ABORTED, end
  // event) and starts a new one (start event, first row). Phase → RUNNING.
  Status Reset(int i, const ResetRequest& r, EnvOutput* out);
  // Ends the episode with OUTCOME_ABORTED (truncated, so a learner may
  // bootstrap): final row + end event; phase → IDLE. No-op without episode.
  void Abort(int i, EnvOutput* out);
  // RUNNING → PAUSED (pending action dropped). Returns false if not running.
  bool Pause(int i);
  // PAUSED → RUNNING; re-emits the current observation as one row (same
  // header as when it was first published) so the new owner can answer it.
  bool Resume(int i, EnvOutput* out);

  // ----- actions (control thread)
  // Classifies an action answering (episode_id, step) from `sender`; an
  // accepted lockstep action becomes the env's pending action, an accepted
  // real-time action its latest command. Counts every verdict.
  ActionVerdict Offer(int i, uint64_t episode_id, uint32_t step, const Action& a,
                      const PeerId& sender);
  // Lockstep timeout: counts it (host and episode).
  void CountTimeout(int i);
  // Real time: age of the latest command [s] measured by the caller.
  bool has_command(int i) const { return slots_[i].has_command; }

  // ----- stepping (pool threads, disjoint i)
  // Steps env i with: its pending action (ACTION_CLIENT), the last applied
  // command (ACTION_HOLD), a stop (ACTION_STOP) or the latest real-time
  // command (ACTION_LATEST). Fills `out` (rows, events); resets at episode
  // end when auto_reset (or real time). Requires phase RUNNING.
  void Step(int i, msg::ActionSource source, EnvOutput* out);

  const HostCounters& counters() const { return counters_; }
  // Sums over envs of Env::counters() and the host's step/episode counts.
  EnvCounters SumEnvCounters() const;
  uint64_t total_steps() const;
  uint64_t total_episodes() const;

 private:
  struct Slot {
    std::unique_ptr<Env> env;
    msg::EnvPhase phase = msg::PHASE_IDLE;
    bool has_episode = false;
    uint64_t episode_count = 0;  // k: resets so far
    uint64_t episode_id = 0;
    uint64_t seed = 0;
    Owner owner;
    bool batched = false;
    int num_humans = -1;  // its curriculum stage's humans (-1: the host's)
    // Lockstep: the action waiting to be applied, and the last accepted
    // (episode, step) to tell duplicates from late actions.
    bool has_pending = false;
    Action pending;
    bool has_accepted = false;
    uint64_t accepted_episode = 0;
    uint32_t accepted_step = 0;
    // Real time: the latest command and the step it answered.
    bool has_command = false;
    Action command;
    uint32_t command_step = 0;
    Action last_applied;
    // Episode statistics.
    double episode_return = 0.0;
    double min_human_dist_m = -1.0;
    uint32_t episode_timeouts = 0;
    uint64_t request_id = 0;
    uint64_t steps = 0;           // over the env's life
    uint64_t episodes = 0;        // finished episodes
    msg::StepHeader last_header;  // of the last observation emitted
  };

  Status StartEpisode(int i, const ResetRequest& r, EnvOutput* out);
  void EmitRow(int i, EnvOutput* out, const msg::StepHeader& h);
  void FillHeader(int i, const StepInfo* info, msg::ActionSource source, uint32_t action_step,
                  msg::StepHeader* h) const;
  void FillWorld(int i, msg::WorldState* w) const;
  void FillEnd(int i, msg::Outcome outcome, msg::EpisodeEvent* e) const;
  void TrackHumans(Slot& s);

  std::shared_ptr<const Model> model_;
  HostOptions opt_;
  ObsLayout layout_;
  std::shared_ptr<const StaticWorld> base_world_;
  int stage_ = 0;
  int num_humans_ = 7;
  std::vector<Slot> slots_;
  HostCounters counters_;
};

msg::Outcome ToMsg(Outcome o);

}  // namespace server
}  // namespace navsafe
