#include "navsafe/evaluator/aggregate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

namespace navsafe {
namespace eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Per-class, per-episode values gathered before the means.
struct ClassColumn {
  std::string name;
  std::vector<size_t> episodes;  // indices into the complete-episode list
  std::vector<double> min_dist, own, hs, hd, as, ad;
  int64_t closer = 0;
  int64_t collisions = 0, collisions_pedestrian_driven = 0;
};
}  // namespace

const char* ZoneKindName(ZoneKind z) { return z == ZoneKind::kDynamic ? "dynamic" : "static"; }

ZoneKind OwnZoneOfVariant(const std::string& variant) {
  return variant == "dz" ? ZoneKind::kDynamic : ZoneKind::kStatic;
}

int AggregateResult::ClassIndex(const std::string& name) const {
  for (size_t i = 0; i < classes.size(); ++i)
    if (classes[i].name == name) return int(i);
  return -1;
}

AggregateResult Aggregator::Compute() const {
  AggregateResult a;
  a.config = cfg_;
  a.own_zone = OwnZoneOfVariant(cfg_.variant);
  const bool dyn = a.own_zone == ZoneKind::kDynamic;

  std::vector<const EpisodeResult*> done;
  std::vector<double> ttg, stg, path, efficiency, spl;
  std::vector<ClassColumn> cols;
  std::map<std::string, size_t> col_of;
  for (const EpisodeResult& r : episodes_) {
    ++a.episodes;
    a.samples += r.samples;
    a.duplicates += r.duplicates;
    a.malformed += r.malformed;
    a.gaps += r.gaps;
    a.server_contact_mismatches += r.server_contact_mismatches;
    a.zone_flag_mismatches += r.zone_flag_mismatches;
    // Class columns exist for every class seen, even in incomplete episodes.
    for (size_t c = 0; c < r.class_names.size(); ++c) {
      if (col_of.count(r.class_names[c])) continue;
      col_of[r.class_names[c]] = cols.size();
      cols.push_back(ClassColumn());
      cols.back().name = r.class_names[c];
    }
    if (!r.complete) {
      ++a.incomplete;
      continue;
    }
    ++a.complete;
    const size_t ei = done.size();
    done.push_back(&r);
    // l / max(p, l); an episode without a start (no samples) is skipped.
    const double l = r.start_goal_m, p = r.path_length_m;
    const double eff =
        std::isfinite(l) && std::isfinite(p) && std::max(p, l) > 0.0 ? l / std::max(p, l) : kNaN;
    if (std::isfinite(eff)) spl.push_back(r.outcome == Outcome::kSuccess ? eff : 0.0);
    if (r.outcome == Outcome::kSuccess && std::isfinite(eff)) efficiency.push_back(eff);
    switch (r.outcome) {
      case Outcome::kSuccess:
        ++a.success;
        ttg.push_back(r.time_s);
        stg.push_back(double(r.steps));
        path.push_back(r.path_length_m);
        break;
      case Outcome::kCollision: {
        ++a.collision;
        const CollisionAttribution& ca = r.collision;
        if (ca.with == CollisionObject::kStatic) ++a.collisions_static;
        if (ca.with != CollisionObject::kHuman) break;
        ++a.collisions_human;
        a.collisions_pedestrian_driven += ca.pedestrian_driven() ? 1 : 0;
        if (const std::string& name = r.CollisionClassName(); !name.empty()) {
          ClassColumn& col = cols[col_of[name]];
          ++col.collisions;
          col.collisions_pedestrian_driven += ca.pedestrian_driven() ? 1 : 0;
        }
        break;
      }
      case Outcome::kTimeout:
        ++a.timeout;
        break;
      default:
        ++a.error;
        break;
    }
    if (r.disagreement == Disagreement::kLaserOnly) ++a.laser_only;
    if (r.disagreement == Disagreement::kGeometryOnly) ++a.geometry_only;
    for (size_t c = 0; c < r.classes.size() && c < r.class_names.size(); ++c) {
      const ClassEpisodeStats& cs = r.classes[c];
      if (!cs.present) continue;
      ClassColumn& col = cols[col_of[r.class_names[c]]];
      col.episodes.push_back(ei);
      col.min_dist.push_back(cs.min_dist_m);
      col.hs.push_back(r.ZoneSeconds(cs.human_steps_static));
      col.hd.push_back(r.ZoneSeconds(cs.human_steps_dynamic));
      col.as.push_back(r.ZoneSeconds(cs.any_steps_static));
      col.ad.push_back(r.ZoneSeconds(cs.any_steps_dynamic));
      col.own.push_back(dyn ? col.hd.back() : col.hs.back());
      col.closer += cs.closer_than_threshold ? 1 : 0;
    }
  }

  a.success_rate = RateEstimate(a.success, a.complete);
  a.collision_rate = RateEstimate(a.collision, a.complete);
  a.timeout_rate = RateEstimate(a.timeout, a.complete);

  auto mean = [this](const std::vector<double>& x, uint64_t salt) {
    if (cfg_.mean_interval == MeanInterval::kBootstrap) {
      return BootstrapEstimate(
          x.size(),
          [&x](const std::vector<size_t>& idx) {
            double s = 0.0;
            for (size_t i : idx) s += x[i];
            return s / double(idx.size());
          },
          cfg_.bootstrap_resamples, cfg_.bootstrap_seed + salt);
    }
    return MeanEstimate(x);
  };
  a.time_to_goal_s = mean(ttg, 1);
  a.steps_to_goal = mean(stg, 2);
  a.path_length_m = mean(path, 3);
  a.path_efficiency = mean(efficiency, 4);
  a.spl = mean(spl, 5);

  double sum_any_s = 0.0, sum_any_d = 0.0;
  int present_classes = 0;
  for (size_t k = 0; k < cols.size(); ++k) {
    const ClassColumn& col = cols[k];
    ClassAggregate ca;
    ca.name = col.name;
    ca.episodes_present = int64_t(col.min_dist.size());
    ca.min_dist_m = mean(col.min_dist, 10 + 8 * k);
    ca.zone_own_s = mean(col.own, 11 + 8 * k);
    ca.zone.human_static_s = mean(col.hs, 12 + 8 * k);
    ca.zone.human_dynamic_s = mean(col.hd, 13 + 8 * k);
    ca.zone.any_static_s = mean(col.as, 14 + 8 * k);
    ca.zone.any_dynamic_s = mean(col.ad, 15 + 8 * k);
    ca.closer_rate = RateEstimate(col.closer, ca.episodes_present);
    ca.min_dists_m = col.min_dist;
    ca.collisions = col.collisions;
    ca.collisions_pedestrian_driven = col.collisions_pedestrian_driven;
    if (ca.episodes_present > 0) {
      ++present_classes;
      sum_any_s += ca.zone.any_static_s.value;
      sum_any_d += ca.zone.any_dynamic_s.value;
    }
    a.classes.push_back(std::move(ca));
  }
  a.t_avg_any_static_s = present_classes > 0 ? sum_any_s / present_classes : kNaN;
  a.t_avg_any_dynamic_s = present_classes > 0 ? sum_any_d / present_classes : kNaN;

  // d_avg / t_avg: mean over classes of the per-class means. The bootstrap
  // resamples whole episodes, so the class means move together.
  struct Entry {
    size_t col;
    double dist, own;
  };
  std::vector<std::vector<Entry>> entries(done.size());
  for (size_t i = 0; i < done.size(); ++i) {
    const EpisodeResult& r = *done[i];
    for (size_t c = 0; c < r.classes.size() && c < r.class_names.size(); ++c) {
      const ClassEpisodeStats& cs = r.classes[c];
      if (!cs.present) continue;
      entries[i].push_back({col_of.at(r.class_names[c]), cs.min_dist_m,
                            r.ZoneSeconds(dyn ? cs.human_steps_dynamic : cs.human_steps_static)});
    }
  }
  std::vector<double> sum(cols.size());
  std::vector<int64_t> cnt(cols.size());
  auto class_average = [&](const std::vector<size_t>& idx, bool dist) {
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(cnt.begin(), cnt.end(), 0);
    for (size_t i : idx)
      for (const Entry& e : entries[i]) {
        sum[e.col] += dist ? e.dist : e.own;
        ++cnt[e.col];
      }
    double total = 0.0;
    int m = 0;
    for (size_t k = 0; k < cols.size(); ++k) {
      if (cnt[k] == 0) continue;
      total += sum[k] / double(cnt[k]);
      ++m;
    }
    return m > 0 ? total / m : kNaN;
  };
  a.d_avg_m = BootstrapEstimate(
      done.size(), [&](const std::vector<size_t>& idx) { return class_average(idx, true); },
      cfg_.bootstrap_resamples, cfg_.bootstrap_seed + 101);
  a.t_avg_s = BootstrapEstimate(
      done.size(), [&](const std::vector<size_t>& idx) { return class_average(idx, false); },
      cfg_.bootstrap_resamples, cfg_.bootstrap_seed + 102);
  a.d_avg_m.n = a.t_avg_s.n = present_classes;
  return a;
}

namespace {

// seed -> per class: (sum of minimum distances, complete episodes).
using SeedGroups = std::map<uint64_t, std::vector<std::pair<double, int>>>;

SeedGroups GroupBySeed(const std::vector<EpisodeResult>& episodes,
                       std::vector<std::string>* names) {
  SeedGroups groups;
  for (const auto& e : episodes) {
    if (!e.complete) continue;
    if (e.class_names.size() > names->size()) *names = e.class_names;
    auto& g = groups[e.seed];
    if (g.size() < e.classes.size()) g.resize(e.classes.size(), {0.0, 0});
    for (size_t c = 0; c < e.classes.size(); ++c) {
      if (!e.classes[c].present) continue;
      g[c].first += e.classes[c].min_dist_m;
      ++g[c].second;
    }
  }
  return groups;
}

// The gap d_a − d_b of one seed's group; false when a class is missing.
bool GroupGap(const std::vector<std::pair<double, int>>& g, size_t a, size_t b, double* gap) {
  if (a >= g.size() || b >= g.size() || g[a].second == 0 || g[b].second == 0) return false;
  *gap = g[a].first / g[a].second - g[b].first / g[b].second;
  return true;
}

}  // namespace

std::vector<PairedGap> PairedClassGaps(const std::vector<EpisodeResult>& episodes) {
  std::vector<std::string> names;
  const SeedGroups groups = GroupBySeed(episodes, &names);
  std::vector<PairedGap> out;
  // Each unordered pair once, the later class first (d_elder − d_adult):
  // the other order is the negative.
  for (size_t a = 0; a < names.size(); ++a) {
    for (size_t b = 0; b < a; ++b) {
      std::vector<double> d;
      double gap = 0;
      for (const auto& [seed, g] : groups) {
        if (GroupGap(g, a, b, &gap)) d.push_back(gap);
      }
      if (d.empty()) continue;
      out.push_back({names[a], names[b], MeanEstimate(d)});
    }
  }
  return out;
}

namespace {

// Per class pair (a later than b), the gap d_a − d_b of every seed whose
// group holds both classes in every view: gaps[v][i] is view v's gap on the
// i-th such seed.
struct PairGaps {
  size_t a = 0, b = 0;
  std::vector<std::vector<double>> gaps;
};
std::vector<PairGaps> GapsPairedAcross(const std::vector<const std::vector<EpisodeResult>*>& views,
                                       std::vector<std::string>* names) {
  std::vector<SeedGroups> groups;
  for (const auto* v : views) {
    std::vector<std::string> n;
    groups.push_back(GroupBySeed(*v, &n));
    if (n.size() > names->size()) *names = n;
  }
  std::vector<PairGaps> out;
  for (size_t a = 0; a < names->size(); ++a) {
    for (size_t b = 0; b < a; ++b) {
      PairGaps p{a, b, std::vector<std::vector<double>>(views.size())};
      for (const auto& [seed, g0] : groups[0]) {
        std::vector<double> x(views.size(), 0.0);
        bool all = GroupGap(g0, a, b, &x[0]);
        for (size_t v = 1; all && v < views.size(); ++v) {
          const auto it = groups[v].find(seed);
          all = it != groups[v].end() && GroupGap(it->second, a, b, &x[v]);
        }
        if (!all) continue;
        for (size_t v = 0; v < views.size(); ++v) p.gaps[v].push_back(x[v]);
      }
      if (!p.gaps[0].empty()) out.push_back(std::move(p));
    }
  }
  return out;
}

std::vector<double> Differences(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> d(x.size());
  for (size_t i = 0; i < x.size(); ++i) d[i] = x[i] - y[i];
  return d;
}

}  // namespace

std::vector<ShuffleEffect> PairedShuffleEffects(const std::vector<EpisodeResult>& truth,
                                                const std::vector<EpisodeResult>& shuffled) {
  std::vector<std::string> names;
  std::vector<ShuffleEffect> out;
  for (const PairGaps& p : GapsPairedAcross({&truth, &shuffled}, &names)) {
    out.push_back({names[p.a], names[p.b], MeanEstimate(p.gaps[0]), MeanEstimate(p.gaps[1]),
                   MeanEstimate(Differences(p.gaps[0], p.gaps[1]))});
  }
  return out;
}

std::vector<SemanticExcess> PairedSemanticExcess(const std::vector<EpisodeResult>& truth,
                                                 const std::vector<EpisodeResult>& shuffled,
                                                 const std::vector<EpisodeResult>& baseline) {
  std::vector<std::string> names;
  std::vector<SemanticExcess> out;
  const bool with_shuffle = !shuffled.empty();
  std::vector<const std::vector<EpisodeResult>*> views = {&truth, &baseline};
  if (with_shuffle) views.push_back(&shuffled);
  for (const PairGaps& p : GapsPairedAcross(views, &names)) {
    SemanticExcess e;
    e.a = names[p.a];
    e.b = names[p.b];
    e.truth_m = MeanEstimate(p.gaps[0]);
    e.baseline_m = MeanEstimate(p.gaps[1]);
    e.excess_m = MeanEstimate(Differences(p.gaps[0], p.gaps[1]));
    if (with_shuffle) {
      e.shuffled_m = MeanEstimate(p.gaps[2]);
      e.removed_m = MeanEstimate(Differences(p.gaps[0], p.gaps[2]));
      if (e.excess_m.value >= kMinExcessForShareM)
        e.removed_share = e.removed_m.value / e.excess_m.value;
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::string SemanticExcessMarkdown(
    const std::vector<std::pair<std::string, std::vector<SemanticExcess>>>& runs) {
  std::ostringstream os;
  os << "| planner | gap | paired seeds | G m | G_baseline m | G − G_baseline m | 95% interval m | "
        "G_shuffled m | (G − G_shuffled) ÷ (G − G_baseline) |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  os.setf(std::ios::fixed);
  for (const auto& [label, rows] : runs) {
    for (const auto& e : rows) {
      os.precision(3);
      os << "| " << label << " | d_" << e.a << " − d_" << e.b << " | " << e.excess_m.n << " | "
         << e.truth_m.value << " | " << e.baseline_m.value << " | " << e.excess_m.value << " | ["
         << e.excess_m.lo << ", " << e.excess_m.hi << "] | ";
      if (e.shuffled_m.n > 0) {
        os << e.shuffled_m.value << " | ";
      } else {
        os << "– | ";
      }
      if (std::isfinite(e.removed_share)) {
        os.precision(2);
        os << e.removed_share;
      } else {
        os << "–";
      }
      os << " |\n";
    }
  }
  return os.str();
}

std::string ShuffleEffectsMarkdown(
    const std::vector<std::pair<std::string, std::vector<ShuffleEffect>>>& runs) {
  std::ostringstream os;
  os << "| planner | gap | paired seeds | true classes m | shuffled m | true − shuffled m | 95% "
        "interval m | share removed |\n|---|---|---|---|---|---|---|---|\n";
  os.setf(std::ios::fixed);
  for (const auto& [label, effects] : runs) {
    for (const auto& e : effects) {
      os.precision(3);
      os << "| " << label << " | d_" << e.a << " − d_" << e.b << " | " << e.effect_m.n << " | "
         << e.truth_m.value << " | " << e.shuffled_m.value << " | " << e.effect_m.value << " | ["
         << e.effect_m.lo << ", " << e.effect_m.hi << "] | ";
      // What share of a positive true gap (the later class kept farther)
      // the shuffle takes away, 100 % = all of it; none for a gap of about
      // nothing or of the other sign.
      if (e.truth_m.value >= 1e-3) {
        os.precision(0);
        os << 100.0 * e.effect_m.value / e.truth_m.value << " %";
      } else {
        os << "–";
      }
      os << " |\n";
    }
  }
  return os.str();
}

std::string PairedGapsMarkdown(
    const std::vector<std::pair<std::string, std::vector<PairedGap>>>& runs) {
  std::ostringstream os;
  os << "| planner | gap | paired seeds | mean m | 95% interval m |\n|---|---|---|---|---|\n";
  os.setf(std::ios::fixed);
  os.precision(3);
  for (const auto& [label, gaps] : runs) {
    for (const auto& g : gaps) {
      os << "| " << label << " | d_" << g.a << " − d_" << g.b << " | " << g.gap_m.n << " | "
         << g.gap_m.value << " | [" << g.gap_m.lo << ", " << g.gap_m.hi << "] |\n";
    }
  }
  return os.str();
}

}  // namespace eval
}  // namespace navsafe
