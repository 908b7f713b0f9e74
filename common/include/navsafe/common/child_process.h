// ChildProcess (navsafe::base): starts a program (fork + exec) for tools,
// tests and benchmarks that drive navsafe-server processes. The child's stdout and
// stderr go to a log file; it is killed (SIGKILL) if the parent dies
// (PR_SET_PDEATHSIG) and, unless Detach()ed, by the destructor. The death
// signal follows the parent *thread*: a child started from a thread dies
// when that thread exits, so start long-lived children from a thread that
// outlives them.
// Thread-safety: one owner thread per object.
#pragma once

#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

#include "navsafe/common/status.h"

namespace navsafe {

class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&& o) noexcept;

  // argv[0] is the program path. `env` entries are added to (or replace in)
  // the parent's environment. `log_path` empty: output inherited.
  Status Start(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env,
               const std::string& log_path);
  bool running();        // reaps the child if it has exited
  void Signal(int sig);  // no-op when not running
  // Waits up to timeout_s for the exit; returns false on timeout. *status
  // gets the exit code (or 128 + signal).
  bool Wait(double timeout_s, int* status = nullptr);
  // SIGTERM, wait up to grace_s, then SIGKILL; returns the exit code.
  int Stop(double grace_s = 5.0);
  void Kill();  // SIGKILL and reap
  pid_t pid() const { return pid_; }
  const std::string& log_path() const { return log_; }
  std::string ReadLog() const;

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::string log_;
};

// Its name before it moved to the base library (server/ then held it).
namespace server {
using navsafe::ChildProcess;
}  // namespace server

}  // namespace navsafe
