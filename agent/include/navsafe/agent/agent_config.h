// Agent configuration: defaults, file loading, validation, and the variant
// switch (raw / sz / dz) that sets the env's reward variant and observation
// zone model together with the network's encoder.
#pragma once

#include <string>

#include "navsafe/agent.pb.h"
#include "navsafe/common/status.h"
#include "navsafe/config.pb.h"

namespace navsafe {
namespace agent {

// The defaults of agent.proto with the repeated size lists filled in
// (lidar 256-128-64, MLP encoder 128-96-32, shared 128).
pb::AgentConfig DefaultAgentConfig();
// Fills empty repeated size lists with their defaults (idempotent).
void FillAgentDefaults(pb::AgentConfig* cfg);
// Checks every field; errors name `source`, the field and the bad value.
Status ValidateAgentConfig(const pb::AgentConfig& cfg, const std::string& source);
// Loads a text-format (.pbtxt/.txt) or JSON (.json) AgentConfig, fills the
// defaults and validates it.
Status LoadAgentConfig(const std::string& path, pb::AgentConfig* out);

// "raw" | "sz" | "dz" → Variant.
Status ParseVariant(const std::string& name, pb::Variant* out);
const char* VariantName(pb::Variant v);
// Sets cfg->variant and makes the env config agree with it:
//   raw: REWARD_BASE,    observation zone ZONE_STATIC, encoder NONE;
//   sz:  REWARD_STATIC,  observation zone ZONE_STATIC, encoder kept (LSTM default);
//   dz:  REWARD_DYNAMIC, observation zone = zones.dynamic_model, encoder kept.
// A sz/dz config whose encoder is NONE gets ENCODER_LSTM.
void ApplyVariant(pb::Variant v, pb::AgentConfig* cfg, config::EnvConfig* env);
// Encoder actually used by a config (NONE for raw).
pb::HumanEncoder EffectiveEncoder(const pb::AgentConfig& cfg);

}  // namespace agent
}  // namespace navsafe
