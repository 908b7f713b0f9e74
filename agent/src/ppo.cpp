#include "navsafe/agent/ppo.h"

#include <algorithm>
#include <cmath>

namespace navsafe {
namespace agent {

namespace {
constexpr double kHalfLog2Pi = 0.91893853320467274178;  // ½ log 2π
}  // namespace

void RolloutBuffer::Resize(int t, int n, int dim) {
  T = t;
  N = n;
  obs_dim = dim;
  const size_t s = size_t(t) * size_t(n);
  obs.assign(s * size_t(dim), 0.0f);
  actions.assign(s * kActionDim, 0.0f);
  logp.assign(s, 0.0f);
  values.assign(s, 0.0f);
  rewards.assign(s, 0.0f);
  terminated.assign(s, 0);
  truncated.assign(s, 0);
  valid.assign(s, 1);
  bootstrap.assign(s, 0.0f);
  last_values.assign(n, 0.0f);
  advantages.assign(s, 0.0f);
  returns.assign(s, 0.0f);
}

LearnerStep ReadStep(const pb::PpoConfig& ppo, double reward, bool done, bool truncated,
                     Outcome outcome) {
  LearnerStep s;
  s.reward = static_cast<float>(reward);
  s.truncated = done && truncated;
  s.terminated = done && !truncated;
  if (s.truncated && outcome == Outcome::kTimeout && ppo.timeout_terminates()) {
    s.truncated = false;
    s.terminated = true;
    s.reward += static_cast<float>(ppo.timeout_reward());
  }
  return s;
}

void ComputeGae(double gamma, double lambda, RolloutBuffer* b) {
  for (int i = 0; i < b->N; ++i) {
    double gae = 0.0;
    for (int t = b->T - 1; t >= 0; --t) {
      const size_t k = b->index(t, i);
      const bool done = b->terminated[k] || b->truncated[k];
      double next;
      if (b->terminated[k]) {
        next = 0.0;
      } else if (b->truncated[k]) {
        next = b->bootstrap[k];
      } else if (t == b->T - 1) {
        next = b->last_values[i];
      } else {
        next = b->values[b->index(t + 1, i)];
      }
      const double delta = b->rewards[k] + gamma * next - b->values[k];
      gae = delta + (done ? 0.0 : gamma * lambda * gae);
      b->advantages[k] = static_cast<float>(gae);
      b->returns[k] = static_cast<float>(gae + b->values[k]);
    }
  }
}

template <typename T>
T GaussianLogProb(const T* u, const T* mean, const T* log_std, int dim) {
  T s = 0;
  for (int j = 0; j < dim; ++j) {
    const T z = (u[j] - mean[j]) * std::exp(-log_std[j]);
    s += T(-0.5) * z * z - log_std[j] - T(kHalfLog2Pi);
  }
  return s;
}

template <typename T>
T GaussianEntropy(const T* log_std, int dim) {
  T s = 0;
  for (int j = 0; j < dim; ++j) s += T(0.5) + T(kHalfLog2Pi) + log_std[j];
  return s;
}

template <typename T>
double PpoLossGrad(const pb::PpoConfig& cfg, PolicyNet<T>* net, const ConstRef<T>& obs,
                   const PpoLossInput<T>& in, bool backward, PpoScratch<T>* sc,
                   PpoLossStats* stats) {
  const int M = in.M;
  const double inv = 1.0 / in.denom;
  net->Forward(obs, &sc->ws);
  const MatX<T>& mean = sc->ws.mean;
  const MatX<T>& value = sc->ws.value;
  const auto log_std = net->log_std();
  T inv_std[kActionDim];
  for (int j = 0; j < kActionDim; ++j) inv_std[j] = std::exp(-log_std[j]);
  const T eps = static_cast<T>(cfg.clip_range());
  const T vclip = static_cast<T>(cfg.value_clip_range());
  sc->d_mean.resize(kActionDim, M);
  sc->d_value.resize(1, M);
  double d_log_std[kActionDim] = {0, 0};
  double pg = 0, vl = 0, kl = 0, clipped = 0;
  for (int b = 0; b < M; ++b) {
    const T* u = in.actions + size_t(b) * kActionDim;
    T z[kActionDim];
    T logp = 0;
    for (int j = 0; j < kActionDim; ++j) {
      z[j] = (u[j] - mean(j, b)) * inv_std[j];
      logp += T(-0.5) * z[j] * z[j] - log_std[j] - T(kHalfLog2Pi);
    }
    const T logratio = logp - in.old_logp[b];
    const T r = std::exp(logratio);
    const T A = in.advantages[b];
    const T s1 = r * A;
    const T rc = std::min(std::max(r, T(1) - eps), T(1) + eps);
    const T s2 = rc * A;
    pg -= double(std::min(s1, s2));
    kl += double((r - T(1)) - logratio);
    if (std::abs(double(r) - 1.0) > double(eps)) clipped += 1.0;
    // d(−min)/dlogp: −A·r when the unclipped term is the minimum, else 0.
    const T g = (s1 <= s2) ? T(-A * r * T(inv)) : T(0);
    for (int j = 0; j < kActionDim; ++j) {
      sc->d_mean(j, b) = g * z[j] * inv_std[j];
      d_log_std[j] += double(g * (z[j] * z[j] - T(1)));
    }
    // Value loss.
    const T v = value(0, b);
    const T R = in.returns[b];
    const T cv = static_cast<T>(cfg.value_coef());
    if (cfg.clip_value()) {
      const T v_old = in.old_values[b];
      const T dv = v - v_old;
      const T vc = v_old + std::min(std::max(dv, -vclip), vclip);
      const T l1 = (v - R) * (v - R), l2 = (vc - R) * (vc - R);
      if (l1 >= l2) {
        vl += double(l1);
        sc->d_value(0, b) = cv * T(2) * (v - R) * T(inv);
      } else {
        vl += double(l2);
        sc->d_value(0, b) = (std::abs(dv) < vclip) ? cv * T(2) * (vc - R) * T(inv) : T(0);
      }
    } else {
      vl += double((v - R) * (v - R));
      sc->d_value(0, b) = cv * T(2) * (v - R) * T(inv);
    }
  }
  const double share = double(M) * inv;  // this part's share of the minibatch
  const double ent = double(GaussianEntropy(log_std.data(), kActionDim));
  const double loss = pg * inv + cfg.value_coef() * vl * inv - cfg.entropy_coef() * ent * share;
  if (stats != nullptr) {
    stats->loss = loss;
    stats->policy_loss = pg * inv;
    stats->value_loss = vl * inv;
    stats->entropy = ent * share;
    stats->approx_kl = kl * inv;
    stats->clip_fraction = clipped * inv;
  }
  if (backward) {
    T* gls = net->params().grad(net->log_std_handle());
    for (int j = 0; j < kActionDim; ++j) {
      gls[j] += static_cast<T>(d_log_std[j] - cfg.entropy_coef() * share);
    }
    net->Backward(obs, sc->d_mean, sc->d_value, &sc->ws);
  }
  return loss;
}

// ------------------------------------------------------------ PpoUpdater

PpoUpdater::PpoUpdater(const pb::PpoConfig& cfg, PolicyNet<float>* net, Parallel2* par)
    : cfg_(cfg), net_(net), par_(par) {
  adam_.Init(net->params().size(), cfg.adam_beta1(), cfg.adam_beta2(), cfg.adam_eps());
  if (par_ != nullptr && par_->enabled()) {
    shadow_ = std::make_unique<PolicyNet<float>>(net->spec());
  }
}

PpoLossStats PpoUpdater::Minibatch(const RolloutBuffer& buf, const int* idx, int m, double lr,
                                   double* grad_norm) {
  const int D = buf.obs_dim;
  obs_.resize(D, m);
  act_.resize(kActionDim, m);
  old_logp_.resize(m);
  adv_.resize(m);
  ret_.resize(m);
  old_v_.resize(m);
  for (int b = 0; b < m; ++b) {
    const size_t k = size_t(idx[b]);
    std::copy_n(buf.obs_row(k), D, obs_.col(b).data());
    act_(0, b) = buf.actions[k * kActionDim];
    act_(1, b) = buf.actions[k * kActionDim + 1];
    old_logp_[b] = buf.logp[k];
    adv_[b] = buf.advantages[k];
    ret_[b] = buf.returns[k];
    old_v_[b] = buf.values[k];
  }
  if (cfg_.normalize_advantage() && m > 1) {
    const double mu = adv_.cast<double>().mean();
    const double var = (adv_.cast<double>().array() - mu).square().sum() / double(m - 1);
    adv_ = ((adv_.cast<double>().array() - mu) / (std::sqrt(var) + 1e-8)).cast<float>();
  }
  PpoLossInput<float> in;
  in.actions = act_.data();
  in.old_logp = old_logp_.data();
  in.advantages = adv_.data();
  in.returns = ret_.data();
  in.old_values = old_v_.data();
  in.M = m;
  in.denom = m;
  ParamSet<float>& ps = net_->params();
  ps.ZeroGrad();
  // The minibatch runs as micro-batches of kMicro samples whose gradients
  // accumulate (every part divides by the whole minibatch's size, so the
  // sum is the minibatch gradient): a 256-sample working set stays in
  // cache, where a 2048-sample one does not. With two threads, even
  // micro-batches run here and odd ones on the shadow network.
  constexpr int kMicro = 256;
  const int chunks = (m + kMicro - 1) / kMicro;
  auto run = [&](PolicyNet<float>* net, PpoScratch<float>* sc, int first, int stride,
                 PpoLossStats* acc) {
    for (int c = first; c < chunks; c += stride) {
      const int b0 = c * kMicro, len = std::min(kMicro, m - b0);
      PpoLossInput<float> part = in;
      part.M = len;
      part.actions += size_t(b0) * kActionDim;
      part.old_logp += b0;
      part.advantages += b0;
      part.returns += b0;
      part.old_values += b0;
      PpoLossStats s;
      PpoLossGrad<float>(cfg_, net, obs_.middleCols(b0, len), part, true, sc, &s);
      acc->loss += s.loss;
      acc->policy_loss += s.policy_loss;
      acc->value_loss += s.value_loss;
      acc->entropy += s.entropy;
      acc->approx_kl += s.approx_kl;
      acc->clip_fraction += s.clip_fraction;
    }
  };
  PpoLossStats st;
  if (shadow_ && chunks >= 2) {
    ParamSet<float>& ps2 = shadow_->params();
    std::copy(ps.values().begin(), ps.values().end(), ps2.values().begin());
    ps2.ZeroGrad();
    PpoLossStats sb;
    par_->Run([&] { run(net_, &scratch_, 0, 2, &st); },
              [&] { run(shadow_.get(), &scratch2_, 1, 2, &sb); });
    Eigen::Map<Eigen::ArrayXf>(ps.grads().data(), Eigen::Index(ps.size())) +=
        Eigen::Map<const Eigen::ArrayXf>(ps2.grads().data(), Eigen::Index(ps2.size()));
    st.loss += sb.loss;
    st.policy_loss += sb.policy_loss;
    st.value_loss += sb.value_loss;
    st.entropy += sb.entropy;
    st.approx_kl += sb.approx_kl;
    st.clip_fraction += sb.clip_fraction;
  } else {
    run(net_, &scratch_, 0, 1, &st);
  }
  const double norm = ClipGradNorm(ps.grads().data(), ps.size(), cfg_.max_grad_norm());
  if (grad_norm != nullptr) *grad_norm = norm;
  adam_.Step(ps.values().data(), ps.grads().data(), lr);
  if (std::isfinite(log_std_cap_)) {
    float* ls = ps.value(net_->log_std_handle());
    for (int j = 0; j < kActionDim; ++j) ls[j] = std::min(ls[j], static_cast<float>(log_std_cap_));
  }
  return st;
}

PpoSchedule ScheduleAt(const pb::PpoConfig& p, double done) {
  done = std::clamp(done, 0.0, 1.0);
  PpoSchedule s;
  s.learning_rate = p.anneal_lr() ? p.learning_rate() * (1.0 - done) : p.learning_rate();
  if (p.has_log_std_cap()) {
    const double end = p.has_log_std_cap_final() ? p.log_std_cap_final() : p.log_std_cap();
    s.log_std_cap = p.log_std_cap() + (end - p.log_std_cap()) * done;
  }
  return s;
}

PpoUpdateStats PpoUpdater::Update(const RolloutBuffer& buf, double lr, Rng* rng,
                                  double log_std_cap) {
  log_std_cap_ = log_std_cap;
  PpoUpdateStats out;
  out.learning_rate = lr;
  order_.clear();
  for (int k = 0; k < buf.size(); ++k) {
    if (buf.valid[k]) order_.push_back(k);
  }
  const int n = static_cast<int>(order_.size());
  out.samples = n;
  if (n == 0) return out;
  // Explained variance of the old values.
  {
    double sr = 0, sr2 = 0, se = 0, se2 = 0;
    for (int k : order_) {
      const double r = buf.returns[k], e = r - buf.values[k];
      sr += r;
      sr2 += r * r;
      se += e;
      se2 += e * e;
    }
    const double vr = sr2 / n - (sr / n) * (sr / n);
    const double ve = se2 / n - (se / n) * (se / n);
    out.explained_variance = vr > 1e-12 ? 1.0 - ve / vr : 0.0;
  }
  const int mb = std::min(cfg_.minibatch_size(), n);
  for (int epoch = 0; epoch < cfg_.epochs(); ++epoch) {
    // Fisher–Yates with our Rng (reproducible everywhere).
    for (int j = n - 1; j > 0; --j) {
      std::swap(order_[j], order_[rng->UniformInt(static_cast<uint32_t>(j + 1))]);
    }
    double epoch_kl = 0;
    int epoch_mbs = 0;
    for (int start = 0; start < n; start += mb) {
      const int m = std::min(mb, n - start);
      if (m < 2 && n >= 2) continue;  // a 1-sample tail adds only noise
      double gn = 0;
      const PpoLossStats st = Minibatch(buf, order_.data() + start, m, lr, &gn);
      out.policy_loss += st.policy_loss;
      out.value_loss += st.value_loss;
      out.entropy += st.entropy;
      out.approx_kl += st.approx_kl;
      out.clip_fraction += st.clip_fraction;
      out.grad_norm += gn;
      ++out.minibatches;
      epoch_kl += st.approx_kl;
      ++epoch_mbs;
    }
    ++out.epochs;
    if (cfg_.target_kl() > 0 && epoch_mbs > 0 && epoch_kl / epoch_mbs > 1.5 * cfg_.target_kl())
      break;
  }
  if (out.minibatches > 0) {
    const double k = 1.0 / out.minibatches;
    out.policy_loss *= k;
    out.value_loss *= k;
    out.entropy *= k;
    out.approx_kl *= k;
    out.clip_fraction *= k;
    out.grad_norm *= k;
  }
  return out;
}

#define NAVSAFE_INSTANTIATE(T)                                                            \
  template T GaussianLogProb<T>(const T*, const T*, const T*, int);                       \
  template T GaussianEntropy<T>(const T*, int);                                           \
  template double PpoLossGrad<T>(const pb::PpoConfig&, PolicyNet<T>*, const ConstRef<T>&, \
                                 const PpoLossInput<T>&, bool, PpoScratch<T>*, PpoLossStats*);
NAVSAFE_INSTANTIATE(float)
NAVSAFE_INSTANTIATE(double)
#undef NAVSAFE_INSTANTIATE

}  // namespace agent
}  // namespace navsafe
