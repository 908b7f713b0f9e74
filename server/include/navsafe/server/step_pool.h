// StepPool: a tiny fork-join pool that runs fn(k) for k in [0, n) on the
// calling thread plus (threads − 1) workers, and returns when all are done.
// Used to step disjoint envs in parallel. Thread-safety: Run() is called by
// one thread at a time (the server's control thread).
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace navsafe {
namespace server {

class StepPool {
 public:
  explicit StepPool(int threads);
  ~StepPool();
  StepPool(const StepPool&) = delete;
  StepPool& operator=(const StepPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs fn(0..n-1); n ≤ 1 runs inline without waking anyone.
  void Run(int n, const std::function<void(int)>& fn);

 private:
  void Worker();
  void Drain();
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  bool quit_ = false;
  const std::function<void(int)>* fn_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0};
  int active_ = 0;  // workers still inside the current generation
};

}  // namespace server
}  // namespace navsafe
