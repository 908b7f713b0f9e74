// ObsNormalizer: running mean/variance normalisation of observations (the
// authors' VecNormalize), part of the policy and saved with it (SPEC §7).
//
// Statistics (Chan et al.'s parallel update of count/mean/M2 per batch):
//   scan   — per beam;
//   human  — per continuous feature (ObsLayout::kHumanContinuous), pooled
//            over the VALID slots (mask = 1) among the first `human_slots`
//            slots (those the encoder reads);
//   robot  — per feature.
// Normalise: x ← clip((x − mean)/sqrt(var + 1e-8), ±clip). One-hot entries,
// the mask and padded slots (mask = 0, all zeros) are never touched, so "no
// human" stays all-zero. Before the first update the normaliser is the
// identity. Not thread-safe for Update(); Normalize() is const and may run
// concurrently.
#pragma once

#include <cstdint>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/common/observation.h"
#include "navsafe/common/status.h"

namespace navsafe {
namespace agent {

struct RunningStats {
  double count = 0.0;
  std::vector<double> mean;
  std::vector<double> var;  // population variance

  void Reset(int dim);
  int dim() const { return static_cast<int>(mean.size()); }
  // Merges a batch given by its count, mean and population variance.
  void Merge(double n, const std::vector<double>& bmean, const std::vector<double>& bvar);
};

class ObsNormalizer {
 public:
  ObsNormalizer() = default;
  // `human_slots`: slots pooled into the human statistics (clamped to
  // layout.max_humans). `enabled` = false makes Normalize a plain copy.
  void Init(const ObsLayout& layout, int human_slots, double clip, bool enabled);

  // Adds n observations (row-major [n × layout.size]); rows holding a
  // non-finite value are skipped and counted in rejected_rows().
  void Update(const float* obs, int n);
  uint64_t rejected_rows() const { return rejected_rows_; }
  // Writes the normalised form of n observations to out (may equal obs).
  void Normalize(const float* obs, int n, float* out) const;

  const ObsLayout& layout() const { return layout_; }
  bool enabled() const { return enabled_; }
  const RunningStats& scan() const { return scan_; }
  const RunningStats& human() const { return human_; }
  const RunningStats& robot() const { return robot_; }

  void ToProto(pb::NormalizerState* out) const;
  // Fails (naming what differs) when the state does not fit this layout or
  // holds non-finite / negative-variance values.
  Status FromProto(const pb::NormalizerState& in);

 private:
  void Refresh();  // cached float shift/scale from the stats
  ObsLayout layout_;
  int human_slots_ = 0;
  double clip_ = 10.0;
  bool enabled_ = true;
  RunningStats scan_, human_, robot_;
  // Cached x' = (x − shift) · scale per feature.
  std::vector<float> scan_shift_, scan_scale_, human_shift_, human_scale_, robot_shift_,
      robot_scale_;
  // Scratch for batch statistics (no allocation per Update after the first).
  std::vector<double> bm_, bv_;
  std::vector<int> rows_;  // finite rows of the current Update()
  uint64_t rejected_rows_ = 0;
};

}  // namespace agent
}  // namespace navsafe
