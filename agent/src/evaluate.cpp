#include "navsafe/agent/evaluate.h"

#include <algorithm>
#include <vector>

#include "navsafe/agent/backend.h"

namespace navsafe {
namespace agent {

Status Evaluate(Policy* policy, std::shared_ptr<const Model> model, const EvalOptions& opt,
                Parallel2* par, EvalResult* out) {
  if (opt.episodes < 1) return Status::InvalidArgument("evaluation needs ≥ 1 episode");
  if (opt.num_envs < 1) return Status::InvalidArgument("evaluation needs ≥ 1 env");
  VecEnvOptions vo;
  vo.num_envs = std::min(opt.num_envs, opt.episodes);
  vo.base_seed = opt.seed;
  vo.stream = SeedStream::kEvaluation;
  vo.num_humans = opt.num_humans;
  vo.benchmark = opt.benchmark;
  vo.benchmark_set = opt.set;
  vo.evaluation_mode = true;
  InProcessBackend backend(model, vo, par);
  const std::string lm = [&] {
    const ObsLayout& a = backend.layout();
    const ObsLayout& b = policy->layout();
    return (a.size == b.size && a.num_beams == b.num_beams && a.max_humans == b.max_humans &&
            a.human_dim == b.human_dim)
               ? std::string()
               : std::string("policy layout (size ") + std::to_string(b.size) +
                     ") does not match the env's (size " + std::to_string(a.size) + ")";
  }();
  if (!lm.empty()) return Status::InvalidArgument(lm);
  NAVSAFE_RETURN_IF_ERROR(backend.Reset());
  const int E = backend.num_envs();
  // Episodes of env i: indices i, i + E, i + 2E, … below opt.episodes.
  std::vector<int> quota(E), done(E, 0), steps(E, 0);
  std::vector<double> ret(E, 0.0);
  for (int i = 0; i < E; ++i) quota[i] = (opt.episodes - i + E - 1) / E;
  std::vector<Action> actions(E);
  Rng rng(MixSeed(opt.seed, 0x6576616c));
  const ActionBox box = backend.action_box();
  const double dt = model->cfg.world().dt_s();
  EvalResult r;
  double sum_ret = 0, sum_steps = 0, sum_time = 0, sum_path = 0;
  while (r.episodes < opt.episodes) {
    policy->Act(backend.obs(), E, opt.deterministic, &rng, box, actions.data(), nullptr);
    NAVSAFE_RETURN_IF_ERROR(backend.Step(actions.data()));
    for (int i = 0; i < E; ++i) {
      if (done[i] >= quota[i]) continue;
      const EnvStepResult& s = backend.result(i);
      ret[i] += s.reward.total;
      ++steps[i];
      if (!s.done) continue;
      ++done[i];
      ++r.episodes;
      sum_ret += ret[i];
      sum_steps += steps[i];
      switch (s.outcome) {
        case Outcome::kSuccess: {
          ++r.success;
          const WorldState& fs = backend.vec_env().final_state(i);
          sum_time += fs.step * dt;
          sum_path += fs.path_length_m;
          break;
        }
        case Outcome::kCollision:
          ++r.collision;
          break;
        case Outcome::kTimeout:
          ++r.timeout;
          break;
        default:
          ++r.other;
      }
      ret[i] = 0.0;
      steps[i] = 0;
    }
  }
  r.mean_return = sum_ret / r.episodes;
  r.mean_steps = sum_steps / r.episodes;
  if (r.success > 0) {
    r.mean_time_to_goal_s = sum_time / r.success;
    r.mean_path_length_m = sum_path / r.success;
  }
  *out = r;
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
