// navsafe::client — drives environments of one or many navsafe-servers over
// DDS (docs/protocol.md): discovers servers, attaches to envs, resets them,
// sends actions and awaits lockstep steps across all attached envs, and
// sends control commands. Observations come as one contiguous float array
// [slots × obs_dim] in the server's ObsLayout, with VecEnv semantics: after
// a step, obs() holds the observations to act on (the next episode's first
// one where an episode ended and the server auto-resets) and result(slot)
// says whether an episode ended, with its final observation in final_obs().
//
// Thread-safety: one user thread calls the methods (thread-compatible);
// DDS listener threads only hand rows over to it under an internal mutex.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/observation.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"
#include "navsafe/idl/dds_setup.h"
#include "navsafe/msg/protocol.h"

namespace navsafe {
namespace client {

struct ClientOptions {
  dds::DdsOptions dds;
  bool apply_environment = true;  // NAVSAFE_* variables override `dds`
  std::string client_id;          // empty: "client-<host>-<pid>-<random>"
  bool subscribe_events = false;  // receive EpisodeEvent samples (callback)
  // Use a server's shared-memory lockstep channel for batched envs when the
  // server offers one on this host (docs/protocol.md); NAVSAFE_SHM=0|1
  // overrides. false: every sample goes over DDS.
  bool shm = true;
  // How long AwaitStep polls a channel before it sleeps [us, 0..100000].
  int shm_poll_us = 500;
  // Lockstep: an action whose step has not advanced after this long is sent
  // again over DDS, and again after each further interval, until the step
  // advances or the wait times out (AwaitStep / Step / WaitObservation).
  // The server takes one action per step and counts the rest as
  // duplicates, so a lost action (a dropped sample, a writer re-matched
  // after a discovery hiccup) costs this delay instead of a deadlock. 0:
  // never re-send [s].
  double action_resend_s = 1.0;
};

// NAVSAFE_SHM=0|1, when set, into *shm (unset: *shm unchanged; another
// value: an error naming it). Client::Create applies it with the other
// NAVSAFE_* variables; programs that resolve their own options and create
// clients with apply_environment = false call it themselves.
Status ShmFromEnvironment(bool* shm);

// One server as seen through its status heartbeat.
struct ServerInfo {
  std::string server_id;
  uint64_t instance = 0;
  bool alive = false;        // its participant is present
  int restarts = 0;          // new instances seen for this id
  msg::ServerStatus status;  // latest heartbeat
  ObsLayout layout;
};

struct EnvRef {
  std::string server_id;
  int env_id = 0;
};

// How envs are (re)started.
struct ResetSpec {
  msg::ResetSource source = msg::RESET_STREAM;
  // RESET_SEED / RESET_BENCHMARK / RESET_SCENARIO: one seed per slot reset,
  // or one seed for all (size 1), or none (seed 0).
  std::vector<uint64_t> seeds;
  std::string scenario;  // RESET_SCENARIO: file name in the server's scenario_dir
  int num_humans = -1;
  bool evaluation = false;  // evaluation goal radius
};

struct AttachOptions {
  bool batched = true;    // batch topics (one sample per server and round)
  bool shm = true;        // batched: through the shared-memory channel where offered
  bool takeover = false;  // take envs owned by another live client
  bool reset = true;      // RESET on attach (else: follow the running episodes)
  ResetSpec reset_spec;
  double timeout_s = 15.0;  // discovery + handshake + first observations
};

// What the last step (or reset) of one slot produced.
struct SlotResult {
  msg::StepHeader header;        // of obs(slot)
  bool episode_ended = false;    // an episode ended: final_header / final_obs() are valid
  msg::StepHeader final_header;  // its last observation (done = true)
};

struct ClientStats {
  uint64_t rows_accepted = 0;
  uint64_t rows_stale = 0;       // duplicate or older than what the slot holds
  uint64_t rows_unattached = 0;  // for envs this client did not attach
  uint64_t rows_malformed = 0;   // wrong size
  uint64_t control_retries = 0;
  uint64_t actions_resent = 0;  // actions sent again (ClientOptions.action_resend_s)
};

class Client {
 public:
  static Status Create(const ClientOptions& opt, std::unique_ptr<Client>* out);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const std::string& client_id() const;

  // ----- discovery
  // Waits until at least `n` servers are alive.
  Status WaitForServers(int n, double timeout_s);
  // Waits until server `id` is alive (with an instance other than
  // `not_instance` when non-zero: a restart).
  Status WaitForServer(const std::string& id, double timeout_s, uint64_t not_instance = 0);
  std::vector<ServerInfo> Servers() const;  // alive ones, by id
  bool Server(const std::string& id, ServerInfo* out) const;

  // ----- envs
  // Appends `envs` as slots (in this order) and, with opt.reset, resets them
  // (handshake: first observations are awaited). All servers must share one
  // observation size.
  Status Attach(const std::vector<EnvRef>& envs, const AttachOptions& opt);
  int num_slots() const;
  int obs_dim() const;
  const ObsLayout& layout() const;
  const EnvRef& slot_env(int slot) const;
  // [num_slots × obs_dim]: the observations to act on. Stable between
  // AwaitStep()/Reset() returning and the next call of either.
  const float* obs() const;
  const float* final_obs(int slot) const;
  const SlotResult& result(int slot) const;

  // ----- lockstep
  // Sends actions[slot] for every slot's current observation (slots whose
  // episode ended without auto-reset are skipped: Reset them).
  Status SendActions(const Action* actions);
  // Waits until every slot has its next observation; copies them into obs().
  // Unavailable on timeout or when a slot's server is gone/restarted
  // (Recover() re-attaches those slots).
  Status AwaitStep(double timeout_s);
  Status Step(const Action* actions, double timeout_s);
  // The same for a subset of slots (actions still indexed by slot): groups
  // of slots can be in flight at once (pipelining; the server steps each
  // group as it arrives). obs()/result() of a slot change only when its
  // group is awaited.
  Status SendActions(const std::vector<int>& slots, const Action* actions);
  Status AwaitStep(const std::vector<int>& slots, double timeout_s);

  // ----- single slot (external planners, real-time servers)
  // Waits for a row of `slot` newer than *seq (0 = any) and copies it.
  Status WaitObservation(int slot, double timeout_s, uint64_t* seq, msg::StepHeader* header,
                         std::vector<float>* obs);
  // Sends `a` answering the newest row of `slot`.
  Status SendAction(int slot, const Action& a);

  // ----- control (replies awaited; errors carry the server's reason)
  Status Reset(const std::vector<int>& slots, const ResetSpec& spec, double timeout_s);
  Status Pause(const std::vector<int>& slots, double timeout_s);
  Status Resume(const std::vector<int>& slots, double timeout_s);
  Status Release(const std::vector<int>& slots, double timeout_s);
  // Curriculum stage of the envs this client has attached on `server_id`
  // (none attached: every env); refused for envs another client owns.
  Status SetStage(const std::string& server_id, int stage, double timeout_s);
  // Any command to one server; fills server_id, client_id and request_id.
  Status SendControl(const std::string& server_id, msg::Control c, double timeout_s,
                     msg::ControlReply* reply = nullptr);
  // The env config `server_id` plays (CONTROL_GET_ENV_CONFIG: its canonical
  // form, common/env_fingerprint.h) and its fingerprint. Errors name the
  // server; a config that does not parse is kCorrupt.
  Status GetEnvConfig(const std::string& server_id, double timeout_s, config::EnvConfig* cfg,
                      uint64_t* fingerprint = nullptr);
  // Whether server `si` plays `mine`: its ServerStatus.env_fingerprint
  // against EnvFingerprint(mine). On a mismatch fetches the server's config
  // and returns InvalidArgument naming the fields that differ ("world.dt_s:
  // 0.2 on the server, 0.1 here"; at most 8, then how many more).
  Status CheckEnvConfig(const ServerInfo& si, const config::EnvConfig& mine, double timeout_s);

  // Re-attaches the slots of servers that restarted (new instance) or came
  // back, resetting them with the attach spec; their results report an
  // ended episode (OUTCOME_ABORTED). Waits up to timeout_s for the servers.
  Status Recover(double timeout_s);

  // Called from a DDS thread for every EpisodeEvent of an attached server
  // (ClientOptions.subscribe_events).
  void SetEpisodeCallback(std::function<void(const msg::EpisodeEvent&)> cb);

  ClientStats stats() const;

  class Impl;

 private:
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace client
}  // namespace navsafe
