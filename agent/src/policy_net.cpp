#include "navsafe/agent/policy_net.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "navsafe/agent/agent_config.h"
#include "navsafe/common/rng.h"

namespace navsafe {
namespace agent {

int NetSpec::HumanSlotsRead() const {
  switch (encoder) {
    case pb::ENCODER_LSTM:
      return std::max(0, std::min(max_humans_read, layout.max_humans));
    case pb::ENCODER_MLP:
      return std::max(0, std::min(mlp_humans, layout.max_humans));
    default:
      return 0;
  }
}

int NetSpec::SemanticDim() const {
  switch (encoder) {
    case pb::ENCODER_LSTM:
      return lstm_hidden;
    case pb::ENCODER_MLP:
      return mlp_sizes.empty() ? (layout.human_dim + 1) * HumanSlotsRead() : mlp_sizes.back();
    default:
      return 0;
  }
}

NetSpec MakeNetSpec(const pb::AgentConfig& cfg_in, const ObsLayout& layout) {
  pb::AgentConfig cfg = cfg_in;
  FillAgentDefaults(&cfg);
  const pb::NetworkConfig& n = cfg.network();
  NetSpec s;
  s.layout = layout;
  s.encoder = EffectiveEncoder(cfg);
  s.lstm_hidden = n.lstm_hidden();
  s.max_humans_read = n.max_humans_read();
  s.mlp_humans = n.mlp_humans();
  s.mlp_sizes.assign(n.mlp_sizes().begin(), n.mlp_sizes().end());
  s.lidar_sizes.assign(n.lidar_sizes().begin(), n.lidar_sizes().end());
  s.shared_sizes.assign(n.shared_sizes().begin(), n.shared_sizes().end());
  s.init_log_std = n.init_log_std();
  s.gain_hidden = n.init_gain_hidden();
  s.gain_actor = n.init_gain_actor();
  s.gain_critic = n.init_gain_critic();
  return s;
}

template <typename T>
PolicyNet<T>::PolicyNet(const NetSpec& spec) : spec_(spec) {
  const ObsLayout& L = spec_.layout;
  int in = L.num_beams;
  for (size_t i = 0; i < spec_.lidar_sizes.size(); ++i) {
    lidar_.emplace_back();
    lidar_.back().Register(&ps_, "lidar" + std::to_string(i), in, spec_.lidar_sizes[i]);
    in = spec_.lidar_sizes[i];
  }
  const int lidar_out = in;
  if (spec_.encoder == pb::ENCODER_LSTM) {
    lstm_.Register(&ps_, "lstm", L.human_dim, ObsLayout::kRobotDim, spec_.lstm_hidden);
  } else if (spec_.encoder == pb::ENCODER_MLP) {
    int m = (L.human_dim + 1) * spec_.HumanSlotsRead();
    for (size_t i = 0; i < spec_.mlp_sizes.size(); ++i) {
      mlp_.emplace_back();
      mlp_.back().Register(&ps_, "mlp" + std::to_string(i), m, spec_.mlp_sizes[i]);
      m = spec_.mlp_sizes[i];
    }
  }
  merged_dim_ = lidar_out + spec_.SemanticDim() + ObsLayout::kRobotDim;
  in = merged_dim_;
  for (size_t i = 0; i < spec_.shared_sizes.size(); ++i) {
    shared_.emplace_back();
    shared_.back().Register(&ps_, "shared" + std::to_string(i), in, spec_.shared_sizes[i]);
    in = spec_.shared_sizes[i];
  }
  actor_.Register(&ps_, "actor", in, kActionDim);
  critic_.Register(&ps_, "critic", in, 1);
  log_std_ = ps_.Add("log_std", kActionDim, 1);
  ps_.Finalize();
}

namespace {

// rows × cols block with orthonormal rows or columns (whichever is fewer),
// times gain. Gaussian draws from our Rng (bit-identical everywhere),
// Householder QR in double, signs fixed by diag(R) so the result is unique.
Eigen::MatrixXd Orthogonal(int rows, int cols, double gain, Rng* rng) {
  const int big = std::max(rows, cols), small = std::min(rows, cols);
  Eigen::MatrixXd a(big, small);
  for (int j = 0; j < small; ++j)
    for (int i = 0; i < big; ++i) a(i, j) = rng->Normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
  for (int j = 0; j < small; ++j) {
    if (r(j, j) < 0) q.col(j) = -q.col(j);
  }
  q *= gain;
  if (rows >= cols) return q;
  return q.transpose();
}

template <typename T>
void InitLinear(ParamSet<T>* ps, const Linear<T>& l, double gain, Rng* rng) {
  ps->ValueMat(l.weight_handle()) = Orthogonal(l.out(), l.in(), gain, rng).template cast<T>();
  ps->ValueMat(l.bias_handle()).setZero();
}

}  // namespace

template <typename T>
void PolicyNet<T>::Init(uint64_t seed) {
  Rng rng(MixSeed(seed, 0x706f6c6963796e65ULL));
  std::fill(ps_.values().begin(), ps_.values().end(), T(0));
  for (const auto& l : lidar_) InitLinear(&ps_, l, spec_.gain_hidden, &rng);
  for (const auto& l : mlp_) InitLinear(&ps_, l, spec_.gain_hidden, &rng);
  for (const auto& l : shared_) InitLinear(&ps_, l, spec_.gain_hidden, &rng);
  InitLinear(&ps_, actor_, spec_.gain_actor, &rng);
  InitLinear(&ps_, critic_, spec_.gain_critic, &rng);
  if (spec_.encoder == pb::ENCODER_LSTM) {
    // Per gate block: orthogonal input, context and recurrent weights.
    const int H = spec_.lstm_hidden;
    const auto& es = ps_.entries();
    for (const auto& e : es) {
      if (e.name != "lstm.wx" && e.name != "lstm.wc" && e.name != "lstm.wh") continue;
      Eigen::Map<MatX<T>> w(ps_.values().data() + e.offset, e.rows, e.cols);
      for (int g = 0; g < 4; ++g) {
        w.middleRows(g * H, H) = Orthogonal(H, e.cols, 1.0, &rng).template cast<T>();
      }
    }
    for (size_t h = 0; h < es.size(); ++h) {
      if (es[h].name == "lstm.b") {
        auto b = ps_.ValueMat(static_cast<int>(h));
        b.setZero();
        b.middleRows(H, H).setConstant(T(1));  // forget gate
      }
    }
  }
  ps_.ValueMat(log_std_).setConstant(static_cast<T>(spec_.init_log_std));
  ps_.ZeroGrad();
}

template <typename T>
void PolicyNet<T>::Forward(const ConstRef<T>& obs, Workspace* ws) const {
  const ObsLayout& L = spec_.layout;
  const int B = static_cast<int>(obs.cols());
  const int hd = L.human_dim;
  const auto robot = obs.middleRows(L.robot_offset, ObsLayout::kRobotDim);

  // LiDAR stream.
  ws->lidar.resize(lidar_.size());
  for (size_t i = 0; i < lidar_.size(); ++i) {
    if (i == 0) {
      lidar_[i].Forward(ps_, obs.middleRows(L.scan_offset, L.num_beams), &ws->lidar[i]);
    } else {
      lidar_[i].Forward(ps_, ws->lidar[i - 1], &ws->lidar[i]);
    }
    ReluForward(&ws->lidar[i]);
  }
  const int dl = lidar_.empty() ? L.num_beams : lidar_.back().out();
  const int ds = spec_.SemanticDim();
  ws->merged.resize(merged_dim_, B);
  if (lidar_.empty()) {
    ws->merged.topRows(dl) = obs.middleRows(L.scan_offset, L.num_beams);
  } else {
    ws->merged.topRows(dl) = ws->lidar.back();
  }

  // Semantic stream.
  const int R = spec_.HumanSlotsRead();
  if (spec_.encoder == pb::ENCODER_LSTM) {
    // K = 1 + the farthest valid slot read in the batch: steps beyond every
    // sample's humans are not run at all.
    int K = 0;
    for (int b = 0; b < B; ++b) {
      for (int s = R - 1; s >= K; --s) {
        if (obs(L.mask_offset + s, b) > T(0.5)) {
          K = s + 1;
          break;
        }
      }
    }
    ws->steps.resize(hd, K * B);
    ws->mask.resize(K, B);
    for (int k = 0; k < K; ++k) {
      const int s = K - 1 - k;  // farthest first, nearest (slot 0) last
      ws->steps.middleCols(k * B, B) = obs.middleRows(L.humans_offset + s * hd, hd);
      ws->mask.row(k) = obs.row(L.mask_offset + s);
    }
    lstm_.Forward(ps_, ws->steps, robot, ws->mask, K, B, &ws->lstm);
    ws->merged.middleRows(dl, ds) = Lstm<T>::FinalH(ws->lstm);
  } else if (spec_.encoder == pb::ENCODER_MLP) {
    ws->mlp_in.resize((hd + 1) * R, B);
    for (int s = 0; s < R; ++s) {
      // Features times the mask: a padded slot reads as exact zeros whatever
      // it holds.
      ws->mlp_in.middleRows(s * (hd + 1), hd) =
          obs.middleRows(L.humans_offset + s * hd, hd) * obs.row(L.mask_offset + s).asDiagonal();
      ws->mlp_in.row(s * (hd + 1) + hd) = obs.row(L.mask_offset + s);
    }
    ws->mlp.resize(mlp_.size());
    for (size_t i = 0; i < mlp_.size(); ++i) {
      mlp_[i].Forward(ps_, i == 0 ? ws->mlp_in : ws->mlp[i - 1], &ws->mlp[i]);
      ReluForward(&ws->mlp[i]);
    }
    ws->merged.middleRows(dl, ds) = mlp_.empty() ? ws->mlp_in : ws->mlp.back();
  }
  ws->merged.bottomRows(ObsLayout::kRobotDim) = robot;

  // Shared trunk and heads.
  ws->shared.resize(shared_.size());
  for (size_t i = 0; i < shared_.size(); ++i) {
    shared_[i].Forward(ps_, i == 0 ? ws->merged : ws->shared[i - 1], &ws->shared[i]);
    ReluForward(&ws->shared[i]);
  }
  const MatX<T>& top = shared_.empty() ? ws->merged : ws->shared.back();
  actor_.Forward(ps_, top, &ws->mean);
  critic_.Forward(ps_, top, &ws->value);
}

template <typename T>
void PolicyNet<T>::Backward(const ConstRef<T>& obs, const ConstRef<T>& d_mean,
                            const ConstRef<T>& d_value, Workspace* ws) {
  const ObsLayout& L = spec_.layout;
  const MatX<T>& top = shared_.empty() ? ws->merged : ws->shared.back();
  actor_.Backward(&ps_, top, d_mean, &ws->d_top);
  critic_.Backward(&ps_, top, d_value, &ws->d_tmp);
  ws->d_top += ws->d_tmp;
  for (int i = static_cast<int>(shared_.size()) - 1; i >= 0; --i) {
    ReluBackward(ws->shared[i], &ws->d_top);
    shared_[i].Backward(&ps_, i == 0 ? ws->merged : ws->shared[i - 1], ws->d_top, &ws->d_tmp);
    ws->d_top.swap(ws->d_tmp);
  }
  // ws->d_top is now dL/dmerged.
  const int dl = lidar_.empty() ? L.num_beams : lidar_.back().out();
  const int ds = spec_.SemanticDim();
  if (!lidar_.empty()) {
    ws->d_a = ws->d_top.topRows(dl);
    for (int i = static_cast<int>(lidar_.size()) - 1; i >= 0; --i) {
      ReluBackward(ws->lidar[i], &ws->d_a);
      if (i == 0) {
        lidar_[i].Backward(&ps_, obs.middleRows(L.scan_offset, L.num_beams), ws->d_a, nullptr);
      } else {
        lidar_[i].Backward(&ps_, ws->lidar[i - 1], ws->d_a, &ws->d_b);
        ws->d_a.swap(ws->d_b);
      }
    }
  }
  if (spec_.encoder == pb::ENCODER_LSTM) {
    ws->d_a = ws->d_top.middleRows(dl, ds);
    lstm_.Backward(&ps_, ws->steps, obs.middleRows(L.robot_offset, ObsLayout::kRobotDim), ws->d_a,
                   &ws->lstm, nullptr, nullptr);
  } else if (spec_.encoder == pb::ENCODER_MLP && !mlp_.empty()) {
    ws->d_a = ws->d_top.middleRows(dl, ds);
    for (int i = static_cast<int>(mlp_.size()) - 1; i >= 0; --i) {
      ReluBackward(ws->mlp[i], &ws->d_a);
      if (i == 0) {
        mlp_[i].Backward(&ps_, ws->mlp_in, ws->d_a, nullptr);
      } else {
        mlp_[i].Backward(&ps_, ws->mlp[i - 1], ws->d_a, &ws->d_b);
        ws->d_a.swap(ws->d_b);
      }
    }
  }
}

template class PolicyNet<float>;
template class PolicyNet<double>;

}  // namespace agent
}  // namespace navsafe
