#include "navsafe/agent/policy.h"

#include <algorithm>
#include <cmath>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/ppo.h"

namespace navsafe {
namespace agent {

namespace {
// Below this batch size the hand-off to the worker costs more than it saves.
constexpr int kMinSplitBatch = 16;

pb::AgentConfig Filled(const pb::AgentConfig& cfg) {
  pb::AgentConfig c = cfg;
  FillAgentDefaults(&c);
  return c;
}
}  // namespace

ActionBox ActionBoxFrom(const config::RobotConfig& r) {
  ActionBox b;
  b.v_min_mps = r.v_min_mps();
  b.v_max_mps = r.v_max_mps();
  b.w_min_radps = r.w_min_radps();
  b.w_max_radps = r.w_max_radps();
  return b;
}

Action MapAction(const ActionBox& box, float u0, float u1) {
  const double a = std::min(1.0, std::max(-1.0, double(u0)));
  const double b = std::min(1.0, std::max(-1.0, double(u1)));
  Action act;
  act.v_mps = box.v_min_mps + 0.5 * (a + 1.0) * (box.v_max_mps - box.v_min_mps);
  act.w_radps = box.w_min_radps + 0.5 * (b + 1.0) * (box.w_max_radps - box.w_min_radps);
  return act;
}

Policy::Policy(const pb::AgentConfig& cfg, const ObsLayout& layout)
    : cfg_(Filled(cfg)), net_(MakeNetSpec(cfg_, layout)) {
  norm_.Init(layout, net_.spec().HumanSlotsRead(), cfg_.network().obs_clip(),
             cfg_.network().normalize_obs());
}

void Policy::Init(uint64_t seed) {
  net_.Init(seed);
  norm_.Init(layout(), net_.spec().HumanSlotsRead(), cfg_.network().obs_clip(),
             cfg_.network().normalize_obs());
}

void Policy::ForwardSplit(const float* x, int n) {
  const int D = layout().size;
  if (par_ != nullptr && par_->enabled() && n >= kMinSplitBatch) {
    const int half = n / 2;
    split_ = half;
    par_->Run([&] { net_.Forward(Eigen::Map<const MatX<float>>(x, D, half), &ws_[0]); },
              [&] {
                net_.Forward(Eigen::Map<const MatX<float>>(x + size_t(half) * D, D, n - half),
                             &ws_[1]);
              });
  } else {
    split_ = n;
    net_.Forward(Eigen::Map<const MatX<float>>(x, D, n), &ws_[0]);
  }
}

void Policy::Act(const float* raw_obs, int n, bool deterministic, Rng* rng, const ActionBox& box,
                 Action* actions, PolicyOutput* out) {
  norm_buf_.resize(size_t(n) * layout().size);
  norm_.Normalize(raw_obs, n, norm_buf_.data());
  ActNormalized(norm_buf_.data(), n, deterministic, rng, box, actions, out);
}

Status ParseDeterministicAction(const std::string& name, Policy::DeterministicAction* out) {
  if (name == "mean") {
    *out = Policy::DeterministicAction::kMean;
  } else if (name == "expected") {
    *out = Policy::DeterministicAction::kExpected;
  } else {
    return Status::InvalidArgument("--action must be mean or expected, got '" + name + "'");
  }
  return Status::Ok();
}

double ExpectedClipped(double mu, double sigma) {
  if (!(sigma > 0.0)) return std::clamp(mu, -1.0, 1.0);
  // E[clip(X, a, b)], X ~ N(mu, sigma²): a·Φ(α) + b·(1 − Φ(β)) +
  // mu·(Φ(β) − Φ(α)) + sigma·(φ(α) − φ(β)), α = (a − mu)/sigma, β = (b − mu)/sigma.
  const double kInvSqrt2 = 0.70710678118654752440, kInvSqrt2Pi = 0.39894228040143267794;
  const double al = (-1.0 - mu) / sigma, be = (1.0 - mu) / sigma;
  const double cdf_a = 0.5 * std::erfc(-al * kInvSqrt2), cdf_b = 0.5 * std::erfc(-be * kInvSqrt2);
  const double pdf_a = kInvSqrt2Pi * std::exp(-0.5 * al * al);
  const double pdf_b = kInvSqrt2Pi * std::exp(-0.5 * be * be);
  return -cdf_a + (1.0 - cdf_b) + mu * (cdf_b - cdf_a) + sigma * (pdf_a - pdf_b);
}

void Policy::ActNormalized(const float* x, int n, bool deterministic, Rng* rng,
                           const ActionBox& box, Action* actions, PolicyOutput* out) {
  ForwardSplit(x, n);
  const auto log_std = net_.log_std();
  const float sd[kActionDim] = {std::exp(log_std[0]), std::exp(log_std[1])};
  if (out != nullptr) {
    out->u.resize(size_t(n) * kActionDim);
    out->logp.resize(n);
    out->value.resize(n);
  }
  for (int b = 0; b < n; ++b) {
    const auto& ws = b < split_ ? ws_[0] : ws_[1];
    const int c = b < split_ ? b : b - split_;
    float mean[kActionDim] = {ws.mean(0, c), ws.mean(1, c)};
    float u[kActionDim];
    for (int j = 0; j < kActionDim; ++j) {
      if (!deterministic) {
        u[j] = mean[j] + sd[j] * static_cast<float>(rng->Normal());
      } else if (det_action_ == DeterministicAction::kExpected) {
        u[j] = static_cast<float>(ExpectedClipped(mean[j], sd[j]));
      } else {
        u[j] = mean[j];
      }
    }
    actions[b] = MapAction(box, u[0], u[1]);
    if (out != nullptr) {
      out->u[size_t(b) * kActionDim] = u[0];
      out->u[size_t(b) * kActionDim + 1] = u[1];
      out->logp[b] = GaussianLogProb<float>(u, mean, log_std.data(), kActionDim);
      out->value[b] = ws.value(0, c);
    }
  }
}

void Policy::Values(const float* x, int n, float* values) {
  ForwardSplit(x, n);
  for (int b = 0; b < n; ++b) {
    values[b] = b < split_ ? ws_[0].value(0, b) : ws_[1].value(0, b - split_);
  }
}

}  // namespace agent
}  // namespace navsafe
