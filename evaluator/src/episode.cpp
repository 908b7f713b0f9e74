#include "navsafe/evaluator/episode.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace navsafe {
namespace eval {

namespace {

bool Finite(double v) { return std::isfinite(v); }
bool FiniteVec(const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// Squared distance from p to the segment ab.
double SegmentDist2(const Vec2& p, const Segment& s) {
  const Vec2 ab = s.b - s.a;
  const double len2 = ab.SquaredNorm();
  double t = len2 > 0.0 ? (p - s.a).Dot(ab) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  return (p - (s.a + ab * t)).SquaredNorm();
}

constexpr double kPi = 3.14159265358979323846;
// A person whose body is nearer the robot's centre than this many robot
// radii at a collision sample is what the laser hit.
constexpr double kHumanReach = 1.5;

}  // namespace

bool InStaticZone(const Vec2& human, const Vec2& robot, double d_sz_m) {
  return (robot - human).SquaredNorm() < d_sz_m * d_sz_m;
}

bool InDynamicZone(const Vec2& human, const Vec2& vel, const Vec2& robot, double d_sz_m,
                   const ZoneParams& z) {
  const double speed = vel.Norm();
  if (speed < 1e-9) return InStaticZone(human, robot, d_sz_m);
  const double radius = z.k_v * speed + d_sz_m;
  const Vec2 d = robot - human;
  if (d.SquaredNorm() >= radius * radius) return false;
  if (!z.sector) return true;
  const double opening = (11.0 * kPi / 6.0) * std::exp(-1.4 * z.a_v * speed) + kPi / 6.0;
  if (opening >= 2.0 * kPi) return true;
  if (d.SquaredNorm() == 0.0) return true;
  // Angle between the heading and the direction to the robot, in [0, π].
  const double cosang = vel.Dot(d) / (speed * d.Norm());
  const double ang = std::acos(std::max(-1.0, std::min(1.0, cosang)));
  return ang <= 0.5 * opening;
}

std::string EpisodeKey::ToString() const {
  std::ostringstream o;
  o << server << "/" << env << "/" << episode;
  return o.str();
}

// The core's names (navsafe::OutcomeName), one table for both.
const char* OutcomeLabel(Outcome o) { return OutcomeName(o); }

bool ParseOutcomeLabel(const std::string& s, Outcome* out) {
  for (Outcome o : {Outcome::kRunning, Outcome::kSuccess, Outcome::kCollision, Outcome::kTimeout,
                    Outcome::kError, Outcome::kAborted}) {
    if (s == OutcomeLabel(o)) {
      *out = o;
      return true;
    }
  }
  return false;
}

const char* SampleVerdictName(SampleVerdict v) {
  switch (v) {
    case SampleVerdict::kAccepted:
      return "accepted";
    case SampleVerdict::kGap:
      return "gap";
    case SampleVerdict::kDuplicate:
      return "duplicate";
    case SampleVerdict::kMalformed:
      return "malformed";
    case SampleVerdict::kNotStarted:
      return "not_started";
  }
  return "unknown";
}

const char* DisagreementName(Disagreement d) {
  switch (d) {
    case Disagreement::kNone:
      return "none";
    case Disagreement::kLaserOnly:
      return "laser_only";
    case Disagreement::kGeometryOnly:
      return "geometry_only";
  }
  return "unknown";
}

const char* CollisionObjectName(CollisionObject o) {
  switch (o) {
    case CollisionObject::kNone:
      return "none";
    case CollisionObject::kHuman:
      return "human";
    case CollisionObject::kStatic:
      return "static";
  }
  return "unknown";
}

bool ParseCollisionObjectName(const std::string& s, CollisionObject* out) {
  for (CollisionObject o :
       {CollisionObject::kNone, CollisionObject::kHuman, CollisionObject::kStatic}) {
    if (s == CollisionObjectName(o)) {
      *out = o;
      return true;
    }
  }
  return false;
}

Status ValidateMetricsConfig(const MetricsConfig& c) {
  if (!(c.closer_threshold_m > 0.0) || !Finite(c.closer_threshold_m))
    return Status::InvalidArgument("metrics: closer_threshold_m must be > 0, got " +
                                   std::to_string(c.closer_threshold_m));
  if (!(c.max_abs_coord_m > 0.0) || !(c.max_radius_m > 0.0) || !(c.max_speed_mps > 0.0))
    return Status::InvalidArgument("metrics: sample bounds must be > 0");
  if (c.max_classes < 1 || c.max_classes > 4096)
    return Status::InvalidArgument("metrics: max_classes must be in [1, 4096], got " +
                                   std::to_string(c.max_classes));
  return Status::Ok();
}

EpisodeAccumulator::EpisodeAccumulator(MetricsConfig cfg) : cfg_(cfg) {}

Status EpisodeAccumulator::Start(const EpisodeKey& key, const EpisodeInfo& info) {
  NAVSAFE_RETURN_IF_ERROR(ValidateMetricsConfig(cfg_));
  const std::string where = "episode " + key.ToString() + ": ";
  if (!(info.dt_s > 0.0) || !Finite(info.dt_s))
    return Status::InvalidArgument(where + "dt_s must be > 0, got " + std::to_string(info.dt_s));
  if (!(info.robot_radius_m > 0.0) || !Finite(info.robot_radius_m))
    return Status::InvalidArgument(where + "robot_radius_m must be > 0, got " +
                                   std::to_string(info.robot_radius_m));
  if (!FiniteVec(info.goal)) return Status::InvalidArgument(where + "goal is not finite");
  if (info.first_step < 0)
    return Status::InvalidArgument(where + "first_step must be >= 0, got " +
                                   std::to_string(info.first_step));
  if (int64_t(info.class_names.size()) > cfg_.max_classes)
    return Status::InvalidArgument(where +
                                   "too many classes: " + std::to_string(info.class_names.size()));
  for (const Segment& s : info.walls)
    if (!FiniteVec(s.a) || !FiniteVec(s.b))
      return Status::InvalidArgument(where + "wall segment is not finite");
  for (const Circle& c : info.obstacles)
    if (!FiniteVec(c.c) || !Finite(c.r) || c.r < 0.0)
      return Status::InvalidArgument(where + "obstacle circle is not finite or has r < 0");
  if (!info.class_static_zone_m.empty()) {
    if (info.class_static_zone_m.size() != info.class_names.size())
      return Status::InvalidArgument(
          where + "class_static_zone_m has " + std::to_string(info.class_static_zone_m.size()) +
          " entries for " + std::to_string(info.class_names.size()) + " classes");
    for (double r : info.class_static_zone_m)
      if (!(r > 0.0) || !Finite(r))
        return Status::InvalidArgument(where + "class_static_zone_m must be > 0, got " +
                                       std::to_string(r));
    if (!Finite(info.zones.k_v) || info.zones.k_v < 0.0 || !Finite(info.zones.a_v) ||
        info.zones.a_v < 0.0)
      return Status::InvalidArgument(where + "zones k_v / a_v must be finite and >= 0");
  }

  info_ = info;
  dynamic_classes_ = info.class_names.empty();
  own_zones_ = !info.class_static_zone_m.empty();
  result_ = EpisodeResult();
  result_.key = key;
  result_.seed = info.seed;
  result_.scenario = info.scenario;
  result_.dt_s = info.dt_s;
  result_.server_path_length_m = std::numeric_limits<double>::quiet_NaN();
  result_.class_names = info.class_names;
  result_.classes.assign(info.class_names.size(), ClassEpisodeStats());
  min_d2_.assign(info.class_names.size(), std::numeric_limits<double>::infinity());
  in_static_.assign(info.class_names.size(), 0);
  in_dynamic_.assign(info.class_names.size(), 0);
  started_ = true;
  ended_ = false;
  first_seen_step_ = -1;
  last_step_ = -1;
  return Status::Ok();
}

bool EpisodeAccumulator::SampleValid(const WorldSample& s) const {
  const double lim = cfg_.max_abs_coord_m;
  auto coord_ok = [lim](const Vec2& p) {
    return FiniteVec(p) && std::fabs(p.x) <= lim && std::fabs(p.y) <= lim;
  };
  auto speed_ok = [this](const Vec2& v) { return FiniteVec(v) && v.Norm() <= cfg_.max_speed_mps; };
  if (s.step < 0) return false;
  if (!coord_ok(s.robot_pos) || !Finite(s.robot_theta_rad) || !Finite(s.robot_v_mps) ||
      !Finite(s.robot_w_radps))
    return false;
  const int32_t ncls = dynamic_classes_ ? cfg_.max_classes : int32_t(info_.class_names.size());
  for (const HumanSample& h : s.humans) {
    if (h.class_index < 0 || h.class_index >= ncls) return false;
    if (!coord_ok(h.pos) || !speed_ok(h.vel)) return false;
    if (!(h.radius_m > 0.0) || !(h.radius_m <= cfg_.max_radius_m)) return false;
  }
  return true;
}

bool EpisodeAccumulator::Contact(const WorldSample& s) const {
  const double ra = info_.robot_radius_m;
  for (const HumanSample& h : s.humans) {
    const double r = ra + h.radius_m;
    if ((h.pos - s.robot_pos).SquaredNorm() < r * r) return true;
  }
  for (const Segment& w : info_.walls)
    if (SegmentDist2(s.robot_pos, w) < ra * ra) return true;
  for (const Circle& c : info_.obstacles) {
    const double r = ra + c.r;
    if ((c.c - s.robot_pos).SquaredNorm() < r * r) return true;
  }
  return false;
}

SampleVerdict EpisodeAccumulator::Add(const WorldSample& s) {
  if (!started_ || ended_) return SampleVerdict::kNotStarted;
  if (!SampleValid(s)) {
    ++result_.malformed;
    return SampleVerdict::kMalformed;
  }
  if (s.step <= last_step_) {
    ++result_.duplicates;
    return SampleVerdict::kDuplicate;
  }
  SampleVerdict verdict = SampleVerdict::kAccepted;
  if (last_step_ >= 0 && s.step != last_step_ + 1) {
    ++result_.gaps;
    verdict = SampleVerdict::kGap;
  }
  const bool first_sample = first_seen_step_ < 0;
  if (first_sample) {
    first_seen_step_ = s.step;
    result_.start_goal_m = (info_.goal - s.robot_pos).Norm();
  } else {
    result_.path_length_m += (s.robot_pos - last_pos_).Norm();
  }
  last_pos_ = s.robot_pos;
  last_step_ = s.step;
  last_.step = s.step;
  last_.robot_pos = s.robot_pos;
  last_.robot_theta_rad = s.robot_theta_rad;
  last_.robot_v_mps = s.robot_v_mps;
  last_.humans.assign(s.humans.begin(), s.humans.end());
  ++result_.samples;

  // Grow the class table when the info named no classes.
  if (dynamic_classes_) {
    for (const HumanSample& h : s.humans) {
      const size_t need = size_t(h.class_index) + 1;
      if (result_.classes.size() < need) {
        for (size_t c = result_.class_names.size(); c < need; ++c)
          result_.class_names.push_back("class" + std::to_string(c));
        result_.classes.resize(need);
        min_d2_.resize(need, std::numeric_limits<double>::infinity());
        in_static_.resize(need, 0);
        in_dynamic_.resize(need, 0);
      }
    }
  }

  // Per-class distances and zone membership of this sample.
  const bool count_zone = s.step >= 1;
  std::fill(in_static_.begin(), in_static_.end(), 0);
  std::fill(in_dynamic_.begin(), in_dynamic_.end(), 0);
  // Per-class human counts of this sample, reusing the result's `count` as
  // the running maximum.
  int32_t counts_buf[16];
  std::vector<int32_t> counts_heap;
  int32_t* counts = counts_buf;
  const size_t ncls = result_.classes.size();
  if (ncls > 16) {
    counts_heap.assign(ncls, 0);
    counts = counts_heap.data();
  } else {
    std::fill(counts_buf, counts_buf + ncls, 0);
  }
  for (const HumanSample& h : s.humans) {
    const size_t c = size_t(h.class_index);
    ClassEpisodeStats& cs = result_.classes[c];
    cs.present = true;
    ++counts[c];
    const double d2 = (h.pos - s.robot_pos).SquaredNorm();
    if (d2 < min_d2_[c]) min_d2_[c] = d2;
    if (first_sample && !(d2 >= cs.start_dist_m * cs.start_dist_m)) cs.start_dist_m = std::sqrt(d2);
    bool zs = h.in_static, zd = h.in_dynamic;
    if (own_zones_) {
      const double dsz = info_.class_static_zone_m[c];
      const bool gs = InStaticZone(h.pos, s.robot_pos, dsz);
      const bool gd = InDynamicZone(h.pos, h.vel, s.robot_pos, dsz, info_.zones);
      result_.zone_flag_mismatches += (gs != zs) + (gd != zd);
      if (cfg_.zones_from_geometry) {
        zs = gs;
        zd = gd;
      }
    }
    if (count_zone) {
      if (zs) {
        ++cs.human_steps_static;
        in_static_[c] = 1;
      }
      if (zd) {
        ++cs.human_steps_dynamic;
        in_dynamic_[c] = 1;
      }
    }
  }
  for (size_t c = 0; c < ncls; ++c) {
    ClassEpisodeStats& cs = result_.classes[c];
    cs.count = std::max(cs.count, counts[c]);
    cs.any_steps_static += in_static_[c];
    cs.any_steps_dynamic += in_dynamic_[c];
  }

  // Geometric contact, ours vs the server's flag.
  const bool contact = Contact(s);
  if (contact) {
    ++result_.contact_steps;
    if (result_.first_contact_step < 0) result_.first_contact_step = s.step;
  }
  if (s.server_contact >= 0 && bool(s.server_contact) != contact)
    ++result_.server_contact_mismatches;
  return verdict;
}

const std::string& EpisodeResult::CollisionClassName() const {
  static const std::string kNone;
  const int32_t c = collision.class_index;
  if (collision.with != CollisionObject::kHuman || c < 0 || size_t(c) >= class_names.size())
    return kNone;
  return class_names[size_t(c)];
}

// The object nearest the robot's centre at the last sample (the laser rule
// measures from the centre), and for a human the closing speeds.
void EpisodeAccumulator::AttributeCollision() {
  CollisionAttribution& a = result_.collision;
  a = CollisionAttribution();
  if (result_.outcome != Outcome::kCollision || result_.samples == 0) return;
  const Vec2 p = last_.robot_pos;
  double best = std::numeric_limits<double>::infinity();
  const HumanSample* nearest = nullptr;
  for (const HumanSample& h : last_.humans) {
    const double gap = (h.pos - p).Norm() - h.radius_m;
    if (gap < best) {
      best = gap;
      nearest = &h;
    }
  }
  for (const Segment& w : info_.walls) {
    const double gap = std::sqrt(SegmentDist2(p, w));
    if (gap < best) {
      best = gap;
      nearest = nullptr;
    }
  }
  for (const Circle& c : info_.obstacles) {
    const double gap = (c.c - p).Norm() - c.r;
    if (gap < best) {
      best = gap;
      nearest = nullptr;
    }
  }
  a.robot_speed_mps = std::fabs(last_.robot_v_mps);
  // The laser sees people and static geometry: with no person within reach
  // of the laser rule (d_r is r_a or r_a × 1.05), it saw static geometry,
  // also when the info carries none (an evaluator given no walls).
  if (nearest && best >= kHumanReach * info_.robot_radius_m) nearest = nullptr;
  if (!nearest) {
    a.with = CollisionObject::kStatic;
    return;
  }
  a.with = CollisionObject::kHuman;
  a.class_index = nearest->class_index;
  const Vec2 d = nearest->pos - p;
  const double n = d.Norm();
  if (n <= 0.0) {
    // Centres coincide: no line of centres; both closed in.
    a.robot_closing_mps = a.robot_speed_mps;
    a.human_closing_mps = nearest->vel.Norm();
    return;
  }
  const Vec2 u = d * (1.0 / n);
  const Vec2 vr{last_.robot_v_mps * std::cos(last_.robot_theta_rad),
                last_.robot_v_mps * std::sin(last_.robot_theta_rad)};
  a.robot_closing_mps = vr.Dot(u);
  a.human_closing_mps = -nearest->vel.Dot(u);
}

void EpisodeAccumulator::Finish() {
  AttributeCollision();
  if (result_.samples > 0) {
    for (const HumanSample& h : last_.humans) {
      const size_t c = size_t(h.class_index);
      if (c >= result_.classes.size()) continue;
      const double d = (h.pos - last_.robot_pos).Norm();
      double& e = result_.classes[c].end_dist_m;
      if (!(d >= e)) e = d;
    }
  }
  for (size_t c = 0; c < result_.classes.size(); ++c) {
    ClassEpisodeStats& cs = result_.classes[c];
    if (cs.present) {
      cs.min_dist_m = std::sqrt(min_d2_[c]);
      cs.closer_than_threshold = cs.min_dist_m < cfg_.closer_threshold_m;
    }
  }
  result_.time_s = double(result_.steps) * info_.dt_s;
  const bool laser = result_.outcome == Outcome::kCollision;
  const bool geom = result_.contact_steps > 0;
  result_.disagreement = laser == geom ? Disagreement::kNone
                         : laser       ? Disagreement::kLaserOnly
                                       : Disagreement::kGeometryOnly;
  ended_ = true;
}

const EpisodeResult& EpisodeAccumulator::End(const EpisodeEnd& end) {
  if (!started_ || ended_) return result_;
  result_.outcome = end.outcome;
  result_.server_path_length_m = end.path_length_m;
  result_.steps = end.steps >= 0 ? end.steps : std::max(0, last_step_);
  std::string reason;
  if (end.outcome == Outcome::kRunning || end.outcome == Outcome::kAborted) {
    reason = std::string("episode ended with outcome ") + OutcomeLabel(end.outcome);
  } else if (result_.samples == 0) {
    reason = "no samples";
  } else if (first_seen_step_ != info_.first_step) {
    reason = "missing head: first sample step " + std::to_string(first_seen_step_) + ", expected " +
             std::to_string(info_.first_step);
  } else if (result_.gaps > 0) {
    reason = std::to_string(result_.gaps) + " gap(s) in the step sequence";
  } else if (end.steps >= 0 && last_step_ != end.steps) {
    reason = "missing tail: last sample step " + std::to_string(last_step_) + ", server says " +
             std::to_string(end.steps) + " steps";
  }
  result_.complete = reason.empty();
  result_.incomplete_reason = reason;
  Finish();
  return result_;
}

const EpisodeResult& EpisodeAccumulator::Abort(const std::string& reason) {
  if (!started_ || ended_) return result_;
  result_.outcome = Outcome::kAborted;
  result_.steps = std::max(0, last_step_);
  result_.complete = false;
  result_.incomplete_reason = reason.empty() ? "aborted" : reason;
  Finish();
  return result_;
}

}  // namespace eval
}  // namespace navsafe
