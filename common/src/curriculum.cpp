#include "navsafe/common/curriculum.h"

#include <algorithm>

namespace navsafe {

Curriculum::Curriculum(const config::CurriculumConfig& cfg, int default_humans)
    : cfg_(cfg), default_humans_(default_humans) {}

int Curriculum::num_stages() const { return std::max(1, cfg_.stage_humans_size()); }

int Curriculum::num_humans() const {
  if (!cfg_.enabled() || cfg_.stage_humans_size() == 0) return default_humans_;
  return cfg_.stage_humans(stage_);
}

double Curriculum::WindowMetric() const {
  if (window_.empty()) return 0.0;
  double s = 0.0;
  for (double v : window_) s += v;
  return s / window_.size();
}

void Curriculum::SetStage(int stage) {
  stage_ = std::clamp(stage, 0, num_stages() - 1);
  window_.clear();
}

bool Curriculum::Record(Outcome outcome, double episode_return) {
  if (!cfg_.enabled()) return false;
  const double v = cfg_.metric() == config::CURRICULUM_SUCCESS_RATE
                       ? (outcome == Outcome::kSuccess ? 1.0 : 0.0)
                       : episode_return;
  window_.push_back(v);
  while (static_cast<int>(window_.size()) > cfg_.window_episodes()) window_.pop_front();
  if (static_cast<int>(window_.size()) < cfg_.window_episodes()) return false;
  const double metric = WindowMetric();
  if (metric >= cfg_.promote_threshold() && stage_ + 1 < num_stages()) {
    SetStage(stage_ + 1);
    return true;
  }
  if (metric < cfg_.demote_threshold() && stage_ > 0) {
    SetStage(stage_ - 1);
    return true;
  }
  return false;
}

}  // namespace navsafe
