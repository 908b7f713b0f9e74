// SimServer: navsafe-server's process — the DDS adapter around a
// RoundEngine (round_engine.h), which owns the K envs and the round logic.
// The adapter owns the DDS entities, decodes samples of the per-env topics,
// the batch topics and the shared-memory channel into the engine's
// ActionIn / ControlRequest, answers controls (with retries), publishes what
// the engine hands it and the server status; lockstep or real-time mode.
//
// Threads: DDS listener callbacks decode samples into an inbox. A lockstep
// action's listener then runs the round itself when no other round runs
// (an inline round, under the round mutex: a thread wake-up saved per
// round); otherwise, and for controls, participant news and real-time ticks,
// the control thread (the one calling Run()) runs it. Rounds never overlap.
// The shared-memory channel has its own thread that takes action batches.
// Stop() is thread-safe (call it from a signal thread); everything else
// belongs to the thread that calls Run().
#pragma once

#include <memory>
#include <string>

#include "navsafe/common/status.h"
#include "navsafe/server/server_config.h"

namespace navsafe {
namespace server {

class SimServer {
 public:
  // Loads the model, creates the DDS entities and, for an explicit server
  // id, listens id_check_s for a live server with the same id: if one
  // exists, fails with a clear error (kUnavailable) and leaves nothing behind.
  static Status Create(const ResolvedServerConfig& cfg, std::unique_ptr<SimServer>* out);
  ~SimServer();

  // Serves until Stop(); then ends running episodes with OUTCOME_ABORTED,
  // publishes their final observations and events and a SERVER_STOPPING
  // status, and returns.
  Status Run();
  // Makes Run() return soon. Thread-safe, idempotent.
  void Stop();

  const std::string& server_id() const;
  uint64_t instance() const;

  class Impl;

 private:
  explicit SimServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace server
}  // namespace navsafe
