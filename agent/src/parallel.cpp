#include "navsafe/agent/parallel.h"

namespace navsafe {
namespace agent {

Parallel2::Parallel2(bool enabled) : enabled_(enabled) {
  if (enabled_) worker_ = std::thread([this] { Loop(); });
}

Parallel2::~Parallel2() {
  if (!enabled_) return;
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_start_.notify_one();
  worker_.join();
}

void Parallel2::Loop() {
  for (;;) {
    const std::function<void()>* job;
    {
      std::unique_lock<std::mutex> lk(mu_);
      cv_start_.wait(lk, [this] { return stop_ || has_job_; });
      if (stop_) return;
      job = job_;
      has_job_ = false;
    }
    (*job)();
    {
      std::lock_guard<std::mutex> lk(mu_);
      job_done_ = true;
    }
    cv_done_.notify_one();
  }
}

void Parallel2::Run(const std::function<void()>& a, const std::function<void()>& b) {
  if (!enabled_) {
    a();
    b();
    return;
  }
  {
    std::lock_guard<std::mutex> lk(mu_);
    job_ = &b;
    job_done_ = false;
    has_job_ = true;
  }
  cv_start_.notify_one();
  a();
  std::unique_lock<std::mutex> lk(mu_);
  cv_done_.wait(lk, [this] { return job_done_; });
}

}  // namespace agent
}  // namespace navsafe
