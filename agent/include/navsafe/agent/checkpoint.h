// Checkpoints: a pb::Checkpoint (weights, normaliser, agent and env
// configs, Adam moments, step counters, RNG state, curriculum stage) in a
// framed file:
//   bytes 0..7   magic "NSAGCKP1"
//   bytes 8..15  payload length (uint64, little-endian)
//   bytes 16..23 FNV-1a 64 hash of the payload (offset basis
//                1469598103934665603, see checkpoint.cpp)
//   bytes 24..   the serialised pb::Checkpoint
// Written atomically (a temporary file in the same directory, fsync'ed,
// then renamed over the target), so a crash never leaves a half-written
// checkpoint under the final name. A truncated, corrupted or foreign file
// is reported as a Status naming the file and what is wrong.
#pragma once

#include <memory>
#include <string>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/adam.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/status.h"
#include "navsafe/config.pb.h"

namespace navsafe {
namespace agent {

inline constexpr uint32_t kCheckpointFormatVersion = 1;

Status WriteCheckpointFile(const std::string& path, const pb::Checkpoint& ckpt);
Status ReadCheckpointFile(const std::string& path, pb::Checkpoint* ckpt);

// Fills agent config, layout, params (+ names/sizes) and the normaliser.
void PolicyToCheckpoint(const Policy& policy, pb::Checkpoint* ckpt);
// Restores weights and normaliser into `policy`, whose config and layout
// must match the checkpoint's (errors name the differing field).
Status PolicyFromCheckpoint(const pb::Checkpoint& ckpt, Policy* policy);
// Builds a Policy from a checkpoint alone (for evaluation); `layout` must be
// the layout of the env it will act in (checked against the checkpoint's).
Status MakePolicyFromCheckpoint(const pb::Checkpoint& ckpt, const ObsLayout& layout,
                                std::unique_ptr<Policy>* out);

void AdamToCheckpoint(const Adam& adam, pb::Checkpoint* ckpt);
Status AdamFromCheckpoint(const pb::Checkpoint& ckpt, Adam* adam);

// What a resumed training run takes from its checkpoint besides the weights.
struct TrainingState {
  int64_t env_steps = 0;
  int64_t updates = 0;
  int64_t episodes = 0;
  int curriculum_stage = 0;
  Rng::State rng{};
};
// Resuming a run of `agent` on `env` from `ckpt` (read from `path`): checks
// that the checkpoint was written by such a run (variant, encoder, reward
// variant, zone model; errors say "<path>: mismatched checkpoint: ..."),
// restores the policy and the optimiser, and returns counters and RNG.
Status RestoreTraining(const pb::Checkpoint& ckpt, const std::string& path,
                       const pb::AgentConfig& agent, const config::EnvConfig& env, Policy* policy,
                       Adam* adam, TrainingState* out);

// Differences that make a checkpoint unusable for `layout` (empty = none).
std::string LayoutMismatch(const pb::ObsLayoutProto& saved, const ObsLayout& layout);
void LayoutToProto(const ObsLayout& layout, pb::ObsLayoutProto* out);

}  // namespace agent
}  // namespace navsafe
