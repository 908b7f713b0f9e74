// The learn/act split of training across processes (`navsafe-agent learn`
// + `navsafe-agent act`): synchronous, on-policy PPO.
//
//   Learner: listens on 127.0.0.1 (loopback TCP, length-prefixed protobuf
//   frames of proto/navsafe/distributed.proto), welcomes rollout workers,
//   publishes the policy (weights + normaliser statistics) tagged with a
//   version = updates so far, waits for `fragments_per_update` fragments of
//   the current version, drops older ones (stale: collected with weights
//   that are no longer current), merges their normaliser statistics, runs
//   one PPO update on their concatenation, and publishes the next version.
//   Curriculum, training log (train_log.jsonl, one line per update, with
//   the fragment counts), checkpoints (the Trainer's format, so `run` and
//   `--resume` take them) as in Trainer.
//
//   Worker: connects, gets its configuration (agent + env config, its
//   number of envs, seeds, worker index) in the Welcome, builds its backend
//   (in-process VecEnv or DdsBackend over a share of the servers' envs),
//   then repeatedly: waits for weights newer than the last it used, acts
//   for rollout_steps steps with them (normaliser updated locally as in
//   Trainer), and sends the fragment with its own normaliser statistics.
//   Envs continue across fragments (a dropped fragment loses nothing but
//   its samples).
//
// With fragments_per_update = number of workers every update uses one
// fragment of each; with fewer, the slower workers' fragments go stale and
// are dropped (that is also how the staleness path is tested).
//
// Thread-safety: a Learner is driven by one thread (it runs an accept
// thread and one reader thread per worker inside); RunWorker blocks its
// calling thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/dds_backend.h"
#include "navsafe/common/status.h"
#include "navsafe/config.pb.h"

namespace navsafe {
namespace agent {

struct LearnerOptions {
  pb::AgentConfig agent;           // variant applied and validated
  config::EnvConfig env;           // the model's config (sent to the workers)
  std::string env_source;          // file it came from (workers resolve relative paths against it)
  std::string out_dir;             // logs and checkpoints; empty = write nothing
  std::string bind = "127.0.0.1";  // listen address (another exposes the port)
  int port = 0;                    // 0 = any free one
  std::string port_file;           // the bound port is written here (empty = not written)
  // Expected workers: the first update waits until this many joined (up to
  // worker_timeout_s); env shares of DDS workers; the default fragments.
  int workers = 1;
  int fragments_per_update = 0;             // 0 = workers
  double worker_timeout_s = 120.0;          // no live worker for this long → error
  bool progress = true;                     // progress line on stderr
  std::string resume;                       // checkpoint to resume from (empty = fresh)
  const std::atomic<bool>* stop = nullptr;  // set: finish the update, checkpoint, stop workers
};

struct LearnerStats {
  int64_t updates = 0;
  int64_t env_steps = 0;  // samples trained on
  int64_t fragments_used = 0;
  int64_t fragments_stale = 0;     // dropped: older version
  int64_t fragments_rejected = 0;  // malformed (shape, future version)
  int64_t workers_seen = 0;
};

class Learner {
 public:
  explicit Learner(const LearnerOptions& opt);
  ~Learner();
  Learner(const Learner&) = delete;
  Learner& operator=(const Learner&) = delete;

  // Builds the policy (or resumes), starts listening.
  Status Init();
  int port() const;
  // Runs updates until total_steps (≤ 0: the config's) samples were trained
  // on, or stop; writes the final checkpoints and sends Stop to workers.
  Status Run(int64_t total_steps = 0);
  const LearnerStats& stats() const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

struct WorkerOptions {
  std::string host = "127.0.0.1";     // the learner's address
  int port = 0;                       // the learner's port, or
  std::string port_file;              // read from this file (waited for)
  std::string backend = "inprocess";  // "inprocess" | "dds"
  // backend dds: servers, domain, seeding, timeouts; num_envs, the share
  // and base_seed come from the learner's Welcome.
  DdsBackendOptions dds;
  int threads = 0;  // 1 | 2; 0 = the agent config's
  double connect_timeout_s = 60.0;
  std::string name;  // for the learner's log
  const std::atomic<bool>* stop = nullptr;
};

struct WorkerStats {
  int64_t fragments = 0;
  int64_t env_steps = 0;
  int64_t last_version = -1;
  int worker_index = -1;
};

// Runs a rollout worker until the learner sends Stop (Ok), the stop flag
// is set (Ok) or an error.
Status RunWorker(const WorkerOptions& opt, WorkerStats* stats);

// Merges the statistics of `delta` into `into` (parallel Welford per
// group); errors name the group whose dimensions differ.
Status MergeNormalizerState(const pb::NormalizerState& delta, pb::NormalizerState* into);

}  // namespace agent
}  // namespace navsafe
