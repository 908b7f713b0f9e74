// Parallel2: runs two tasks at once, one on the calling thread and one on a
// single persistent worker thread (the machines this runs on have 2 cores;
// more threads never helped). With `enabled` false both tasks run on the
// caller, in order a then b, so results never depend on the setting as long
// as the tasks touch disjoint data.
//
// Thread-safety: Run() must be called from one thread at a time.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace navsafe {
namespace agent {

class Parallel2 {
 public:
  explicit Parallel2(bool enabled);
  ~Parallel2();
  Parallel2(const Parallel2&) = delete;
  Parallel2& operator=(const Parallel2&) = delete;

  bool enabled() const { return enabled_; }
  // Runs a() here and b() on the worker; returns when both have finished.
  void Run(const std::function<void()>& a, const std::function<void()>& b);

 private:
  void Loop();
  bool enabled_;
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_start_, cv_done_;
  const std::function<void()>* job_ = nullptr;
  bool has_job_ = false;
  bool job_done_ = false;
  bool stop_ = false;
};

}  // namespace agent
}  // namespace navsafe
