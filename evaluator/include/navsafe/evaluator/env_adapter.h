// The in-process path: plain samples straight from a navsafe::Env (training
// loops, the benchmark bench, tests), the same structs the DDS adapter and
// the record replay produce. Pure functions of the env's const state;
// thread-safe as far as the env is not being stepped concurrently.
#pragma once

#include "navsafe/common/env.h"
#include "navsafe/evaluator/sample.h"

namespace navsafe {
namespace eval {

// Episode info of the env's current episode: goal, dt, radius, class names,
// the classes' static zones and the zone model (for the own-zone check) and
// the static geometry (walls, obstacles) for geometric contact.
EpisodeInfo InfoFromEnv(const Env& env);
// Zone parameters and per-class static radii of a model.
ZoneParams ZoneParamsFromModel(const Model& m);
std::vector<double> ClassStaticZones(const Model& m);
std::vector<std::string> ClassNames(const Model& m);
// The env's current state as a sample; `info` (the last step's) adds the
// laser minimum and the env's own contact flag. `with_scan` copies the scan.
void SampleFromEnv(const Env& env, const StepInfo* info, bool with_scan, WorldSample* out);

}  // namespace eval
}  // namespace navsafe
