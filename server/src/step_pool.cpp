#include "navsafe/server/step_pool.h"

namespace navsafe {
namespace server {

StepPool::StepPool(int threads) {
  for (int t = 1; t < threads; ++t) workers_.emplace_back([this] { Worker(); });
}

StepPool::~StepPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    quit_ = true;
  }
  start_cv_.notify_all();
  for (auto& w : workers_) w.join();
}

void StepPool::Drain() {
  for (int k = next_.fetch_add(1); k < n_; k = next_.fetch_add(1)) (*fn_)(k);
}

void StepPool::Run(int n, const std::function<void(int)>& fn) {
  if (n <= 0) return;
  if (n == 1 || workers_.empty()) {
    for (int k = 0; k < n; ++k) fn(k);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = &fn;
    n_ = n;
    next_.store(0);
    active_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_cv_.notify_all();
  Drain();
  std::unique_lock<std::mutex> lock(mu_);
  done_cv_.wait(lock, [this] { return active_ == 0; });
  fn_ = nullptr;
}

void StepPool::Worker() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      start_cv_.wait(lock, [&] { return quit_ || generation_ != seen; });
      if (quit_) return;
      seen = generation_;
    }
    Drain();
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--active_ == 0) done_cv_.notify_one();
    }
  }
}

}  // namespace server
}  // namespace navsafe
