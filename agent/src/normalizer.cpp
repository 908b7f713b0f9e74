#include "navsafe/agent/normalizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace navsafe {
namespace agent {

namespace {
constexpr double kVarEps = 1e-8;
}  // namespace

void RunningStats::Reset(int dim) {
  count = 0.0;
  mean.assign(dim, 0.0);
  var.assign(dim, 1.0);
}

void RunningStats::Merge(double n, const std::vector<double>& bmean,
                         const std::vector<double>& bvar) {
  if (n <= 0.0) return;
  const double tot = count + n;
  for (int j = 0; j < dim(); ++j) {
    const double delta = bmean[j] - mean[j];
    const double m2 =
        (count > 0.0 ? var[j] * count : 0.0) + bvar[j] * n + delta * delta * count * n / tot;
    mean[j] += delta * n / tot;
    var[j] = m2 / tot;
  }
  count = tot;
}

void ObsNormalizer::Init(const ObsLayout& layout, int human_slots, double clip, bool enabled) {
  layout_ = layout;
  human_slots_ = std::max(0, std::min(human_slots, layout.max_humans));
  clip_ = clip;
  enabled_ = enabled;
  scan_.Reset(layout.num_beams);
  human_.Reset(ObsLayout::kHumanContinuous);
  robot_.Reset(ObsLayout::kRobotDim);
  Refresh();
}

void ObsNormalizer::Update(const float* obs_in, int n_in) {
  if (!enabled_ || n_in <= 0) return;
  const ObsLayout& L = layout_;
  rows_.clear();
  for (int r = 0; r < n_in; ++r) {
    const float* o = obs_in + size_t(r) * L.size;
    bool finite = true;
    for (int j = 0; j < L.size; ++j) finite &= std::isfinite(o[j]);
    if (finite) {
      rows_.push_back(r);
    } else {
      ++rejected_rows_;
    }
  }
  const int n = static_cast<int>(rows_.size());
  if (n == 0) return;
  const float* obs = obs_in;
  auto row = [&](int i) { return obs + size_t(rows_[i]) * L.size; };
  auto block = [&](int offset, int dim, RunningStats* st) {
    bm_.assign(dim, 0.0);
    bv_.assign(dim, 0.0);
    for (int r = 0; r < n; ++r) {
      const float* x = row(r) + offset;
      for (int j = 0; j < dim; ++j) bm_[j] += x[j];
    }
    for (int j = 0; j < dim; ++j) bm_[j] /= n;
    for (int r = 0; r < n; ++r) {
      const float* x = row(r) + offset;
      for (int j = 0; j < dim; ++j) {
        const double d = x[j] - bm_[j];
        bv_[j] += d * d;
      }
    }
    for (int j = 0; j < dim; ++j) bv_[j] /= n;
    st->Merge(n, bm_, bv_);
  };
  block(L.scan_offset, L.num_beams, &scan_);
  block(L.robot_offset, ObsLayout::kRobotDim, &robot_);
  // Humans: only valid slots, pooled.
  const int hc = ObsLayout::kHumanContinuous;
  bm_.assign(hc, 0.0);
  bv_.assign(hc, 0.0);
  int count = 0;
  for (int r = 0; r < n; ++r) {
    const float* o = row(r);
    for (int s = 0; s < human_slots_; ++s) {
      if (!(o[L.mask_offset + s] > 0.5f)) continue;
      const float* x = o + L.humans_offset + s * L.human_dim;
      for (int j = 0; j < hc; ++j) bm_[j] += x[j];
      ++count;
    }
  }
  if (count > 0) {
    for (int j = 0; j < hc; ++j) bm_[j] /= count;
    for (int r = 0; r < n; ++r) {
      const float* o = row(r);
      for (int s = 0; s < human_slots_; ++s) {
        if (!(o[L.mask_offset + s] > 0.5f)) continue;
        const float* x = o + L.humans_offset + s * L.human_dim;
        for (int j = 0; j < hc; ++j) {
          const double d = x[j] - bm_[j];
          bv_[j] += d * d;
        }
      }
    }
    for (int j = 0; j < hc; ++j) bv_[j] /= count;
    human_.Merge(count, bm_, bv_);
  }
  Refresh();
}

void ObsNormalizer::Refresh() {
  auto fill = [](const RunningStats& st, std::vector<float>* shift, std::vector<float>* scale) {
    shift->resize(st.dim());
    scale->resize(st.dim());
    for (int j = 0; j < st.dim(); ++j) {
      if (st.count > 0.0) {
        (*shift)[j] = static_cast<float>(st.mean[j]);
        (*scale)[j] = static_cast<float>(1.0 / std::sqrt(st.var[j] + kVarEps));
      } else {
        (*shift)[j] = 0.0f;
        (*scale)[j] = 1.0f;
      }
    }
  };
  fill(scan_, &scan_shift_, &scan_scale_);
  fill(human_, &human_shift_, &human_scale_);
  fill(robot_, &robot_shift_, &robot_scale_);
}

void ObsNormalizer::Normalize(const float* obs, int n, float* out) const {
  const ObsLayout& L = layout_;
  if (out != obs) std::memcpy(out, obs, sizeof(float) * size_t(n) * L.size);
  // A non-finite input reads as 0 in the normalised space (the running
  // mean), never as NaN or ±clip.
  auto zero_nonfinite = [&] {
    for (size_t j = 0; j < size_t(n) * L.size; ++j) {
      if (!std::isfinite(out[j])) out[j] = 0.0f;
    }
  };
  if (!enabled_) {
    zero_nonfinite();
    return;
  }
  const float c = static_cast<float>(clip_);
  auto apply = [c](float* x, const float* shift, const float* scale, int dim) {
    for (int j = 0; j < dim; ++j) {
      const float v = std::min(c, std::max(-c, (x[j] - shift[j]) * scale[j]));
      x[j] = std::isfinite(x[j]) ? v : 0.0f;
    }
  };
  for (int r = 0; r < n; ++r) {
    float* o = out + size_t(r) * L.size;
    apply(o + L.scan_offset, scan_shift_.data(), scan_scale_.data(), L.num_beams);
    apply(o + L.robot_offset, robot_shift_.data(), robot_scale_.data(), ObsLayout::kRobotDim);
    for (int s = 0; s < L.max_humans; ++s) {
      if (!(o[L.mask_offset + s] > 0.5f)) continue;
      apply(o + L.humans_offset + s * L.human_dim, human_shift_.data(), human_scale_.data(),
            ObsLayout::kHumanContinuous);
    }
  }
  zero_nonfinite();  // one-hot, mask and padded entries
}

namespace {

void StatsToProto(const RunningStats& st, pb::RunningStats* out) {
  out->set_count(st.count);
  out->clear_mean();
  out->clear_var();
  for (double m : st.mean) out->add_mean(m);
  for (double v : st.var) out->add_var(v);
}

Status StatsFromProto(const pb::RunningStats& in, int dim, const char* what, RunningStats* st) {
  if (in.mean_size() != dim || in.var_size() != dim) {
    return Status::InvalidArgument(std::string("normalizer.") + what + ": expected " +
                                   std::to_string(dim) + " features, checkpoint has " +
                                   std::to_string(in.mean_size()));
  }
  if (!std::isfinite(in.count()) || in.count() < 0.0) {
    return Status::Corrupt(std::string("normalizer.") + what + ".count is " +
                           std::to_string(in.count()));
  }
  st->Reset(dim);
  st->count = in.count();
  for (int j = 0; j < dim; ++j) {
    if (!std::isfinite(in.mean(j)) || !std::isfinite(in.var(j)) || in.var(j) < 0.0) {
      return Status::Corrupt(std::string("normalizer.") + what + " feature " + std::to_string(j) +
                             " has mean " + std::to_string(in.mean(j)) + ", var " +
                             std::to_string(in.var(j)));
    }
    st->mean[j] = in.mean(j);
    st->var[j] = in.var(j);
  }
  return Status::Ok();
}

}  // namespace

void ObsNormalizer::ToProto(pb::NormalizerState* out) const {
  StatsToProto(scan_, out->mutable_scan());
  StatsToProto(human_, out->mutable_human());
  StatsToProto(robot_, out->mutable_robot());
  out->set_human_slots(human_slots_);
}

Status ObsNormalizer::FromProto(const pb::NormalizerState& in) {
  if (in.human_slots() != human_slots_) {
    return Status::InvalidArgument("normalizer.human_slots: expected " +
                                   std::to_string(human_slots_) + ", checkpoint has " +
                                   std::to_string(in.human_slots()));
  }
  RunningStats scan, human, robot;
  NAVSAFE_RETURN_IF_ERROR(StatsFromProto(in.scan(), layout_.num_beams, "scan", &scan));
  NAVSAFE_RETURN_IF_ERROR(StatsFromProto(in.human(), ObsLayout::kHumanContinuous, "human", &human));
  NAVSAFE_RETURN_IF_ERROR(StatsFromProto(in.robot(), ObsLayout::kRobotDim, "robot", &robot));
  scan_ = std::move(scan);
  human_ = std::move(human);
  robot_ = std::move(robot);
  Refresh();
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
