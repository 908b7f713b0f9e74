// RunPolicyOverDds: inference only — a trained policy drives the robots of
// navsafe-servers (`navsafe-agent run --backend dds`), for evaluation and
// deployment.
//
// By default it starts nothing itself: it attaches to every env of the
// servers without resetting them and acts on whatever observation arrives
// (episodes started by the servers' own stream or scheduled by an
// evaluator through the control topic), one batched inference per poll
// over all envs with a fresh observation. Lockstep and real-time servers
// both work: an action answers the newest observation of its env.
//
// Ownership: a server accepts actions only from the client that reset (or
// resumed) an env. Envs owned by another client are left alone — with a
// warning naming the owner — unless `takeover`, which claims a running env
// with RESUME + takeover (its episode continues unchanged). With `reset`
// the envs are reset at attach (RESET_STREAM) and, on servers without
// auto-reset, again after every episode (standalone use).
//
// Episodes are counted from the servers' EpisodeEvent END samples of the
// episodes this process acted in (the event topic also replays earlier
// ones); `episodes` > 0 stops after that many. SIGINT/SIGTERM
// (the `stop` flag) stop it; envs it owns are released on the way out.
//
// Thread-safety: blocks the calling thread; DDS threads only queue events.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/status.h"
#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace agent {

struct DdsRunOptions {
  dds::DdsOptions dds;                  // used as given (see ResolveDdsOptions)
  bool shm = true;                      // client::ClientOptions::shm
  std::string client_id;                // empty = derived
  std::vector<std::string> server_ids;  // empty: discover
  int num_servers = 1;                  // discover: wait for this many, then use every server found
  bool deterministic = true;
  // Deterministic action: the clipped mean or E[clip(u)] (policy.h).
  Policy::DeterministicAction action = Policy::DeterministicAction::kMean;
  uint64_t seed = 1;  // action sampling (stochastic)
  int episodes = 0;   // stop after this many episodes ended (0 = until stopped)
  bool reset = false;
  bool takeover = false;
  int threads = 1;  // batched inference on 1 or 2 threads
  double discovery_timeout_s = 30.0;
  double idle_timeout_s = 0.0;  // no observation for this long → stop (0 = never)
  bool print_episodes = true;   // one stdout line per ended episode
  const std::atomic<bool>* stop = nullptr;
};

struct DdsRunResult {
  int episodes = 0;
  int success = 0, collision = 0, timeout = 0, other = 0;
  int64_t actions = 0;     // action samples sent
  double mean_return = 0;  // over ended episodes
  double mean_steps = 0;
  double mean_time_to_goal_s = 0;  // successful episodes, sim seconds
  int envs = 0;                    // envs attached
  int claimed = 0;                 // RESUME-with-takeover claims sent
  std::string stop_reason;
};

// Runs `ckpt`'s policy on the servers until stopped or `episodes` ended.
Status RunPolicyOverDds(const pb::Checkpoint& ckpt, const DdsRunOptions& opt, DdsRunResult* out);

}  // namespace agent
}  // namespace navsafe
