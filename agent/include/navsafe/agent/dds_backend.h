// DdsBackend: the EnvBackend over navsafe-server processes (navsafe::client),
// so the trainer (and a rollout worker) drives remote envs exactly as it
// drives an in-process VecEnv.
//
// Layout: the backend attaches to the envs of one or more servers found on
// the DDS domain and partition (or named) and keeps one fixed slot per env,
// ordered by server then env id. Each server gets its own Client (its own
// participant), so a server that dies only stalls its own envs.
//
// Stepping: Step() sends every live server its batch of actions first, then
// waits for each server's batch of observations (batched lockstep: one
// sample per server and round each way).
//
// Episodes: a finished episode reports done, its outcome and reward, and
// its final observation (final_obs) for the timeout bootstrap; obs() holds
// the next episode's first observation. Seeding (DdsSeeding):
//  * kBackend (default): every episode is started by the backend with
//    RESET_SEED; slot j's m-th episode gets EpisodeSeed(stream, base_seed,
//    m·N + j) with N = num_envs(), which is exactly VecEnv(N, base_seed)'s
//    seeding, whatever the number of servers — and server replicas that share
//    one config never duplicate each other's episodes. Costs one control
//    round trip per finished episode (the server's own auto-reset episode is
//    aborted at step 0 and replaced).
//  * kServerStream: RESET_STREAM; the servers' auto-reset streams (one server
//    with K envs and base_seed S ≡ VecEnv(K, S)). Curriculum through
//    SET_STAGE (a server-wide setting: it also changes the human count of
//    other clients' envs on that server).
//
// valid: a transition is valid when the server applied the policy's command
// (action_source ACTION_CLIENT, not rejected); a lockstep timeout that
// substituted HOLD/STOP makes it invalid (the learner drops it).
//
// A server that leaves (its participant is lost, it restarted, or a step
// is not back within step_timeout_s) leaves the batch: its slots report
// done + truncated with outcome kAborted and valid = false in that step
// (final_obs = the observation acted on, so the λ-chain is cut with a
// bootstrap), then valid = false, done = false, reward 0 and a frozen
// observation while it is away. Every rejoin_poll_s the backend looks for
// it: the same instance answering again (a slow server) continues; a new
// instance under the same id (a restart) is re-attached with Client::Recover
// and reset; after rebind_after_s a server never seen before (a replica
// restarted under a derived id) can take the slots over. The rejoin step
// is invalid too (the policy did not act on its observation). The slot
// layout never changes, so the trainer's buffers stay valid; aborted
// episodes count as failures in the trainer's curriculum window, and the
// invalid slot-steps count as env steps in its budget. With no server left
// in the batch, Step() blocks until one is back (all_lost_timeout_s, then
// Unavailable) instead of producing rollouts of invalid steps.
//
// Checks at Create: every server is lockstep, has the learner's profile,
// dt, max_steps, action box and observation layout. The server computes
// the reward of its own env config: with check_reward_variant a zone term
// that the learner's reward variant does not have (e.g. a static-zone
// penalty in a dz run) is an error from Step(). Start the servers with the
// variant's env config (`navsafe-agent env-config`); the observation's zone
// model cannot be checked from here.
//
// Thread-safety: one thread drives a DdsBackend (the EnvBackend contract);
// DDS threads only hand data to the clients inside.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/agent/backend.h"
#include "navsafe/common/model.h"
#include "navsafe/common/scenario.h"
#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace agent {

enum class DdsSeeding {
  kBackend,       // RESET_SEED per episode from the backend's own stream
  kServerStream,  // RESET_STREAM: the servers' seed streams
};
const char* DdsSeedingName(DdsSeeding s);  // "backend", "server"
Status ParseDdsSeeding(const std::string& name, DdsSeeding* out);

struct DdsBackendOptions {
  // Domain, partition, transport, QoS file: used as given (the caller
  // applies NAVSAFE_* variables and flags; see ResolveDdsOptions).
  dds::DdsOptions dds;
  // Batched envs through a server's shared-memory lockstep channel when it
  // offers one on this host (client::ClientOptions::shm; the command line
  // takes NAVSAFE_SHM).
  bool shm = true;
  // Prefix of the per-server client ids (max 40 chars); empty = derived.
  std::string client_id;
  // Servers to use, by id; empty = discover `num_servers` on the partition
  // (the first ones by id once that many are alive).
  std::vector<std::string> server_ids;
  int num_servers = 1;
  // Slots: 0 = every env (of the share) of the servers used; else exactly
  // this many, spread evenly over the servers.
  int num_envs = 0;
  // Use only envs with env_id % share_count == share_index (rollout
  // workers sharing servers).
  int share_index = 0;
  int share_count = 1;
  DdsSeeding seeding = DdsSeeding::kBackend;
  uint64_t base_seed = 1;                     // kBackend: the episode stream's base seed
  SeedStream stream = SeedStream::kTraining;  // kBackend
  bool takeover = false;                      // attach envs owned by another live client
  double discovery_timeout_s = 30.0;          // waiting for the servers at Create
  double attach_timeout_s = 30.0;             // handshake + first observations
  double step_timeout_s = 5.0;                // a step not back in this → the server leaves
  double control_timeout_s = 10.0;            // resets, SET_STAGE, recover
  double rejoin_poll_s = 0.5;                 // how often departed servers are looked for
  double rebind_after_s = 10.0;               // gone this long: a new server may take its slots
  double all_lost_timeout_s = 600.0;          // every server gone this long: Step() fails
  bool check_reward_variant = true;
};

struct DdsBackendStats {
  int64_t steps = 0;                // Step() calls
  int64_t server_losses = 0;        // a server left the batch
  int64_t rejoins = 0;              // ... and came back (same or new instance)
  int64_t rebinds = 0;              // slots taken over by another server
  int64_t invalid_transitions = 0;  // slot-steps reported valid = false
  int64_t substituted_actions = 0;  // the server applied something other than the policy's action
  int64_t reseeds = 0;              // kBackend: episodes started by the backend
};

class DdsBackend : public EnvBackend {
 public:
  // Discovers/attaches nothing yet beyond finding the servers and checking
  // them against `model` (the learner's env); Reset() attaches. `model`
  // must outlive the backend.
  static Status Create(const DdsBackendOptions& opt, std::shared_ptr<const Model> model,
                       std::unique_ptr<DdsBackend>* out);
  ~DdsBackend() override;
  DdsBackend(const DdsBackend&) = delete;
  DdsBackend& operator=(const DdsBackend&) = delete;

  int num_envs() const override;
  const ObsLayout& layout() const override;
  ActionBox action_box() const override;
  // First call: attaches (and resets) every slot; later calls reset them.
  Status Reset() override;
  Status Step(const Action* actions) override;
  const float* obs() const override;
  const EnvStepResult& result(int i) const override;
  const float* final_obs(int i) const override;
  void SetNumHumans(int n) override;
  int num_humans() const override;

  // Slots whose server is in the batch now.
  int active_envs() const;
  // The server id of each server group (in slot order) and its slot count.
  std::vector<std::pair<std::string, int>> servers() const;
  const DdsBackendStats& stats() const;

  class Impl;

 private:
  explicit DdsBackend(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Domain/partition/transport for a process: `flags` (only the non-empty
// ones: domain "-1" / "" = unset) over NAVSAFE_* variables over defaults.
// Errors name the flag or variable.
Status ResolveDdsOptions(const std::string& domain_flag, const std::string& partition_flag,
                         const std::string& transport_flag, dds::DdsOptions* out);

}  // namespace agent
}  // namespace navsafe
