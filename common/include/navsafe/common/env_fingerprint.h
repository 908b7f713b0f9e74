// One env config, one number: the canonical form of an EnvConfig, its
// fingerprint, and the fields in which two configs differ. A server reports
// the fingerprint of the config it plays (ServerStatus.env_fingerprint); a
// learner, `navsafe-agent run` and the evaluator compare it with their own
// instead of comparing fields one by one, and on a mismatch fetch the
// server's config to name the fields that differ.
//
// Canonical form: every unset singular field reads as its value — its
// default — except the fields whose presence the simulation reads
// (world.num_static_obstacles_min, pedestrians.classes[].reward_zone_m),
// which keep it; world.map_yaml keeps its file name only (the folder differs
// between hosts; the map's content is not hashed). Both sides are expected
// to hash the config after BuildModel (Model::cfg: the class table and the
// curriculum filled in).
//
// Thread-safe (pure functions).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/config.pb.h"

namespace navsafe {

config::EnvConfig CanonicalEnvConfig(const config::EnvConfig& cfg);
// FNV-1a 64 of the canonical form's deterministic serialization; never 0
// (0 on the wire means "not reported").
uint64_t EnvFingerprint(const config::EnvConfig& cfg);
// "0x" and 16 hex digits.
std::string FingerprintToString(uint64_t fp);
// The differences of the canonical forms of `a` and `b`, one per field, as
// "world.dt_s: 0.1 vs 0.2" (a's value first); empty when they are the same.
std::vector<std::string> EnvConfigDiff(const config::EnvConfig& a, const config::EnvConfig& b);
// The canonical form in text format (what a server sends on request), and
// back; the parse error names the field.
std::string EnvConfigToText(const config::EnvConfig& cfg);
Status EnvConfigFromText(const std::string& text, config::EnvConfig* out);

}  // namespace navsafe
