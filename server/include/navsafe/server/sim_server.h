// SimServer: navsafe-server's whole process logic — K envs (an EnvHost)
// behind the DDS topics of docs/protocol.md, in lockstep or real-time mode.
//
// Threads: DDS listener callbacks only copy samples into an inbox and wake
// the control thread (the one calling Run()); the control thread handles
// controls, classifies actions, decides timeouts, steps the ready envs on a
// StepPool and publishes. Stop() is thread-safe (call it from a signal
// thread); everything else belongs to the thread that calls Run().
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
