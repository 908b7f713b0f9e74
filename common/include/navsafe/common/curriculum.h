// Curriculum (paper §III-E): stages of human counts, promotion when the
// windowed metric (success rate by default, or mean episode reward) reaches
// the promote threshold, demotion when it falls below the demote threshold.
// The window restarts on every stage change. Not thread-safe.
#pragma once

#include <deque>

#include "navsafe/common/types.h"
#include "navsafe/config.pb.h"

namespace navsafe {

class Curriculum {
 public:
  explicit Curriculum(const config::CurriculumConfig& cfg, int default_humans);

  // Records one finished episode; returns true when the stage changed.
  bool Record(Outcome outcome, double episode_return);
  int stage() const { return stage_; }
  int num_stages() const;
  int num_humans() const;
  double WindowMetric() const;
  void SetStage(int stage);

 private:
  config::CurriculumConfig cfg_;
  int default_humans_;
  int stage_ = 0;
  std::deque<double> window_;
};

}  // namespace navsafe
