#include "navsafe/evaluator/shuffle_ceiling.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace navsafe {
namespace eval {

namespace {

int IndexOf(const std::vector<std::string>& names, const std::string& n) {
  const auto it = std::find(names.begin(), names.end(), n);
  return it == names.end() ? -1 : int(it - names.begin());
}

// One used episode: per class its minimum distance and its cap.
struct CeilingEpisode {
  std::vector<double> d, cap;  // per class index; every class is present
};

// Mean over the episodes of D_k(label) for the class k told `label`.
double MeanBerthDistance(const std::vector<CeilingEpisode>& eps, size_t k, double berth) {
  double sum = 0.0;
  for (const CeilingEpisode& e : eps) sum += std::min(e.cap[k], std::max(e.d[k], berth));
  return sum / double(eps.size());
}

}  // namespace

Status ComputeShuffleCeiling(const std::vector<EpisodeResult>& episodes, const std::string& hi,
                             const std::string& lo, const std::vector<std::vector<double>>& berths,
                             ShuffleCeiling* out) {
  *out = ShuffleCeiling();
  out->hi = hi;
  out->lo = lo;
  const EpisodeResult* first = nullptr;
  for (const EpisodeResult& r : episodes)
    if (r.complete && r.success()) {
      first = &r;
      break;
    }
  if (!first) return Status::InvalidArgument("shuffle ceiling: no complete successful episode");
  out->class_names = first->class_names;
  const std::vector<std::string>& names = out->class_names;
  const int h = IndexOf(names, hi), l = IndexOf(names, lo);
  if (h < 0 || l < 0 || h == l)
    return Status::InvalidArgument(
        "shuffle ceiling: the gap needs two classes of the episodes, got '" + hi + "' and '" + lo +
        "'");
  const size_t k = names.size();
  if (k > 6) return Status::InvalidArgument("shuffle ceiling: more than 6 classes");
  for (const auto& b : berths) {
    if (b.size() != k)
      return Status::InvalidArgument("shuffle ceiling: a berth vector has " +
                                     std::to_string(b.size()) + " entries for " +
                                     std::to_string(k) + " classes");
    for (double r : b)
      if (!(r >= 0.0))
        return Status::InvalidArgument("shuffle ceiling: a berth is negative or NaN");
  }

  // The episodes: every class's minimum distance and cap (a class present
  // with no start or end distance is capped by its minimum: it stays as it was).
  std::vector<CeilingEpisode> eps;
  for (const EpisodeResult& r : episodes) {
    if (!r.complete || !r.success() || r.class_names != names || r.classes.size() != k) continue;
    // The uniform reading tells hi and lo every label: an episode without
    // some class cannot say what that class's label would do, so it is left out.
    if (!std::all_of(r.classes.begin(), r.classes.end(),
                     [](const ClassEpisodeStats& cs) { return cs.present; }))
      continue;
    CeilingEpisode e;
    for (const ClassEpisodeStats& cs : r.classes) {
      double cap = std::fmin(cs.start_dist_m, cs.end_dist_m);  // fmin skips one NaN
      if (std::isnan(cap)) cap = cs.min_dist_m;
      e.d.push_back(cs.min_dist_m);
      e.cap.push_back(std::max(cap, cs.min_dist_m));
    }
    eps.push_back(std::move(e));
  }
  out->episodes = int64_t(eps.size());
  if (eps.empty())
    return Status::InvalidArgument(
        "shuffle ceiling: no complete successful episode holds every class");

  std::vector<std::vector<int>> perms, derangements;
  std::vector<int> p(k);
  std::iota(p.begin(), p.end(), 0);
  do {
    perms.push_back(p);
    bool fixed = false;
    for (size_t i = 0; i < k; ++i) fixed = fixed || p[i] == int(i);
    if (!fixed) derangements.push_back(p);
  } while (std::next_permutation(p.begin(), p.end()));
  std::vector<int> swap(k);
  std::iota(swap.begin(), swap.end(), 0);
  std::swap(swap[size_t(h)], swap[size_t(l)]);

  for (const auto& b : berths) {
    // D of the hi and lo classes told each label.
    std::vector<double> dh(k), dl(k);
    for (size_t lab = 0; lab < k; ++lab) {
      dh[lab] = MeanBerthDistance(eps, size_t(h), b[lab]);
      dl[lab] = MeanBerthDistance(eps, size_t(l), b[lab]);
    }
    auto gap = [&](const std::vector<std::vector<int>>& ps) {
      double s = 0.0;
      for (const auto& q : ps) s += dh[size_t(q[size_t(h)])] - dl[size_t(q[size_t(l)])];
      return s / double(ps.size());
    };
    CeilingReading c;
    c.berth_m = b;
    c.d_hi_m = dh[size_t(h)];
    c.d_lo_m = dl[size_t(l)];
    c.truth_m = c.d_hi_m - c.d_lo_m;
    c.uniform_m = gap(perms);
    c.derange_m = gap(derangements);
    c.swap_m = gap({swap});
    out->readings.push_back(std::move(c));
  }
  return Status::Ok();
}

std::vector<std::vector<double>> StandardCeilingBerths(const std::vector<std::string>& class_names,
                                                       const std::string& hi, const std::string& lo,
                                                       const std::vector<double>& radii_m) {
  std::vector<std::vector<double>> out;
  const int h = IndexOf(class_names, hi), l = IndexOf(class_names, lo);
  if (h < 0 || l < 0) return out;
  auto add = [&out](std::vector<double> b) {
    if (std::find(out.begin(), out.end(), b) == out.end()) out.push_back(std::move(b));
  };
  for (double r : radii_m) {
    std::vector<double> only(class_names.size(), 0.0);
    only[size_t(h)] = r;
    add(only);
  }
  for (double r : radii_m) {
    std::vector<double> all_but(class_names.size(), r);
    all_but[size_t(l)] = 0.0;
    add(all_but);
  }
  return out;
}

std::string ShuffleCeilingMarkdown(const ShuffleCeiling& c) {
  std::ostringstream os;
  os << "| berth m (";
  for (size_t i = 0; i < c.class_names.size(); ++i) os << (i ? " / " : "") << c.class_names[i];
  os << ") | d_" << c.hi << " m | d_" << c.lo << " m | d_" << c.hi << " − d_" << c.lo
     << " m | removed, uniform | removed, derangement | removed, swap "
        "|\n|---|---|---|---|---|---|---|\n";
  os.setf(std::ios::fixed);
  for (const CeilingReading& r : c.readings) {
    os << "| ";
    for (size_t i = 0; i < r.berth_m.size(); ++i) {
      os << (i ? " / " : "");
      if (std::isinf(r.berth_m[i])) {
        os << "∞";
      } else {
        os.precision(1);
        os << r.berth_m[i];
      }
    }
    os.precision(2);
    os << " | " << r.d_hi_m << " | " << r.d_lo_m << " | " << r.truth_m << " | ";
    if (r.truth_m > 1e-3) {
      // Whole percent; a reading equal to the truth up to rounding is 0 %, not −0 %.
      auto pct = [&r](double reading) {
        const double p = std::round(100.0 * r.Removed(reading));
        return std::to_string(int64_t(p == 0.0 ? 0.0 : p)) + " %";
      };
      os << pct(r.uniform_m) << " | " << pct(r.derange_m) << " | " << pct(r.swap_m) << " |\n";
    } else {
      os << "– | – | – |\n";
    }
  }
  return os.str();
}

}  // namespace eval
}  // namespace navsafe
