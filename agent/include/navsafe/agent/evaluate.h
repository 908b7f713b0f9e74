// Evaluation of a policy in process: a fixed set of episodes from the
// evaluation seed stream (never overlapping training seeds), the SPEC §8
// benchmark generator and the evaluation goal radius, with the normaliser
// frozen. Episode k·num_envs + i runs in env i, and exactly the episodes
// with index < `episodes` are counted, so the set does not depend on
// num_envs or threading.
#pragma once

#include <memory>

#include "navsafe/agent/parallel.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/model.h"
#include "navsafe/common/scenario.h"

namespace navsafe {
namespace agent {

struct EvalOptions {
  int episodes = 500;
  bool deterministic = true;
  uint64_t seed = 1;      // base seed of the evaluation stream
  bool benchmark = true;  // SPEC §8 generator (else the config's random episodes)
  BenchmarkSet set = PaperBenchmarkSet();
  int num_humans = -1;  // random episodes only; −1 = the config's
  int num_envs = 16;
};

struct EvalResult {
  int episodes = 0;
  int success = 0, collision = 0, timeout = 0, other = 0;  // other: error/aborted
  double mean_return = 0;
  double mean_steps = 0;
  double mean_time_to_goal_s = 0;  // successful episodes, sim seconds (steps × dt)
  double mean_path_length_m = 0;   // successful episodes
};

// `policy` acts (its normaliser is not updated). `par` may be null.
Status Evaluate(Policy* policy, std::shared_ptr<const Model> model, const EvalOptions& opt,
                Parallel2* par, EvalResult* out);

}  // namespace agent
}  // namespace navsafe
