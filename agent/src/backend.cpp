#include "navsafe/agent/backend.h"

namespace navsafe {
namespace agent {

InProcessBackend::InProcessBackend(std::shared_ptr<const Model> model, const VecEnvOptions& opt,
                                   Parallel2* par)
    : model_(model), vec_(model, opt), par_(par), box_(ActionBoxFrom(model->cfg.robot())) {
  results_.resize(vec_.num_envs());
}

Status InProcessBackend::Reset() {
  for (auto& r : results_) r = EnvStepResult();
  return vec_.ResetAll();
}

Status InProcessBackend::Step(const Action* actions) {
  const int n = vec_.num_envs();
  if (par_ != nullptr && par_->enabled() && n >= 2) {
    const int half = n / 2;
    par_->Run([&] { vec_.StepRange(0, half, actions); }, [&] { vec_.StepRange(half, n, actions); });
  } else {
    vec_.StepRange(0, n, actions);
  }
  for (int i = 0; i < n; ++i) {
    const StepInfo& info = vec_.info(i);
    EnvStepResult& r = results_[i];
    r.reward = info.reward;
    r.outcome = info.outcome;
    r.done = info.done;
    r.truncated = info.truncated;
    r.valid = true;
    r.applied_v_mps = info.applied.v_mps;
    r.applied_w_radps = info.applied.w_radps;
  }
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
