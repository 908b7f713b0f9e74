// Shared helpers of the agent tests: hand-built observation layouts and
// random observations (no dependency on the env implementation).
#pragma once

#include <vector>

#include "navsafe/common/observation.h"
#include "navsafe/common/rng.h"

namespace navsafe {
namespace agent {
namespace testing {

// scan | humans | mask | robot, as documented in observation.h.
inline ObsLayout MakeLayout(int beams, int max_humans, int class_capacity) {
  ObsLayout L;
  L.num_beams = beams;
  L.max_humans = max_humans;
  L.class_capacity = class_capacity;
  L.human_dim = ObsLayout::kHumanContinuous + class_capacity;
  L.scan_offset = 0;
  L.humans_offset = beams;
  L.mask_offset = L.humans_offset + max_humans * L.human_dim;
  L.robot_offset = L.mask_offset + max_humans;
  L.size = L.robot_offset + ObsLayout::kRobotDim;
  return L;
}

// One observation with `n` humans (valid slots 0..n−1), random features.
inline void RandomObs(const ObsLayout& L, int n, Rng* rng, float* o) {
  for (int j = 0; j < L.size; ++j) o[j] = 0.0f;
  for (int j = 0; j < L.num_beams; ++j) o[L.scan_offset + j] = float(rng->Uniform(0.2, 8.0));
  for (int s = 0; s < n && s < L.max_humans; ++s) {
    float* h = o + L.humans_offset + s * L.human_dim;
    for (int j = 0; j < ObsLayout::kHumanContinuous; ++j) h[j] = float(rng->Normal());
    h[ObsLayout::kHumanContinuous + rng->UniformInt(L.class_capacity)] = 1.0f;
    o[L.mask_offset + s] = 1.0f;
  }
  for (int j = 0; j < ObsLayout::kRobotDim; ++j) o[L.robot_offset + j] = float(rng->Normal());
}

}  // namespace testing
}  // namespace agent
}  // namespace navsafe
