// PolicyNet: the actor-critic network of SPEC §7, on normalised observations.
//
//   scan [num_beams] ─ Linear/ReLU × lidar_sizes ───────────────┐
//   humans ─ LSTM over the nearest max_humans_read slots,        ├─ concat ─ Linear/ReLU ×
//   shared_sizes ─┬─ mean [2]
//            farthest first, input = slot ⊕ robot (or MLP over   │ └─ value [1] mlp_humans
//            flattened slots incl. mask; none for raw)┤   log_std [2]: free parameters
//   robot [10] ──────────────────────────────────────────────────┘
//
// Observations are column-major [obs_dim × B] (a row-major [B × obs_dim]
// array reinterpreted), laid out by ObsLayout. The LSTM reads, for a sample
// with n valid slots, slots n−1 … 0 (nearest last); padded slots (mask 0)
// are skipped, never fed; 0 humans → a zero encoding.
//
// Thread-safety: Forward() is const and may run concurrently with distinct
// Workspaces; Backward() accumulates into the ParamSet (one caller).
#pragma once

#include <cstdint>
#include <vector>

#include "navsafe/agent.pb.h"
#include "navsafe/agent/layers.h"
#include "navsafe/agent/params.h"
#include "navsafe/common/observation.h"

namespace navsafe {
namespace agent {

// Everything that fixes the network's shape.
struct NetSpec {
  ObsLayout layout;
  pb::HumanEncoder encoder = pb::ENCODER_LSTM;
  int lstm_hidden = 64;
  int max_humans_read = 10;  // clamped to layout.max_humans
  int mlp_humans = 6;        // clamped to layout.max_humans
  std::vector<int> mlp_sizes{128, 96, 32};
  std::vector<int> lidar_sizes{256, 128, 64};
  std::vector<int> shared_sizes{128};
  double init_log_std = -0.5;
  double gain_hidden = 1.4142135623730951;
  double gain_actor = 0.01;
  double gain_critic = 1.0;

  // Slots the semantic encoder reads (0 without one).
  int HumanSlotsRead() const;
  // Width of the semantic encoding (0 without one).
  int SemanticDim() const;
};

NetSpec MakeNetSpec(const pb::AgentConfig& cfg, const ObsLayout& layout);

static constexpr int kActionDim = 2;

template <typename T>
class PolicyNet {
 public:
  // Buffers of one forward/backward pass; reuse one per thread and batch
  // size class to avoid allocation.
  struct Workspace {
    std::vector<MatX<T>> lidar;  // outputs of each LiDAR layer
    MatX<T> steps, mask;         // LSTM inputs [hd × K·B], [K × B]
    typename Lstm<T>::Cache lstm;
    MatX<T> mlp_in;  // [(hd+1)·N × B]
    std::vector<MatX<T>> mlp;
    MatX<T> merged;  // [lidar ⊕ semantic ⊕ robot × B]
    std::vector<MatX<T>> shared;
    MatX<T> mean;   // [2 × B]
    MatX<T> value;  // [1 × B]
    // Backward scratch.
    MatX<T> d_top, d_tmp, d_merged, d_a, d_b;
  };

  explicit PolicyNet(const NetSpec& spec);

  // Orthogonal initialisation (gains from the spec), zero biases, LSTM
  // forget-gate bias 1, log_std = init_log_std. Deterministic in the seed.
  void Init(uint64_t seed);

  const NetSpec& spec() const { return spec_; }
  ParamSet<T>& params() { return ps_; }
  const ParamSet<T>& params() const { return ps_; }
  int log_std_handle() const { return log_std_; }
  Eigen::Map<const VecX<T>> log_std() const {
    return Eigen::Map<const VecX<T>>(ps_.value(log_std_), kActionDim);
  }

  // obs [obs_dim × B] (normalised). Fills ws->mean and ws->value.
  void Forward(const ConstRef<T>& obs, Workspace* ws) const;
  // After Forward() on the same obs and ws: accumulates the gradients of a
  // loss with dL/dmean = d_mean [2 × B] and dL/dvalue = d_value [1 × B].
  // (The log_std gradient is the caller's: it does not depend on obs.)
  void Backward(const ConstRef<T>& obs, const ConstRef<T>& d_mean, const ConstRef<T>& d_value,
                Workspace* ws);

  // Copies parameter values from a network of the same spec (any scalar).
  template <typename U>
  void CopyParamsFrom(const PolicyNet<U>& other) {
    const auto& src = other.params().values();
    auto& dst = ps_.values();
    for (size_t j = 0; j < dst.size(); ++j) dst[j] = static_cast<T>(src[j]);
  }

 private:
  NetSpec spec_;
  ParamSet<T> ps_;
  std::vector<Linear<T>> lidar_;
  Lstm<T> lstm_;
  std::vector<Linear<T>> mlp_;
  std::vector<Linear<T>> shared_;
  Linear<T> actor_, critic_;
  int log_std_ = -1;
  int merged_dim_ = 0;
};

}  // namespace agent
}  // namespace navsafe
