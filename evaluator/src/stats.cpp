#include "navsafe/evaluator/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace navsafe {
namespace eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// SplitMix64: a small deterministic generator for the bootstrap (no shared
// state, so the results do not depend on anything else drawing numbers).
uint64_t SplitMix(uint64_t* s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Percentile(std::vector<double>* v, double p) {
  // Linear interpolation between closest ranks.
  std::sort(v->begin(), v->end());
  const double pos = p * double(v->size() - 1);
  const size_t i = size_t(std::floor(pos));
  const size_t j = std::min(v->size() - 1, i + 1);
  const double f = pos - double(i);
  return (*v)[i] * (1.0 - f) + (*v)[j] * f;
}
}  // namespace

Interval WilsonInterval(int64_t successes, int64_t n, double z) {
  if (n <= 0) return {kNaN, kNaN};
  const double nn = double(n);
  const double p = double(successes) / nn;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

Estimate RateEstimate(int64_t successes, int64_t n) {
  Estimate e;
  e.n = n;
  if (n <= 0) {
    e.value = e.lo = e.hi = kNaN;
    return e;
  }
  e.value = double(successes) / double(n);
  const Interval iv = WilsonInterval(successes, n);
  e.lo = iv.lo;
  e.hi = iv.hi;
  return e;
}

double StudentT975(int64_t df) {
  static const double kTable[31] = {kNaN,   12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646,
                                    2.3060, 2.2622,  2.2281, 2.2010, 2.1788, 2.1604, 2.1448, 2.1314,
                                    2.1199, 2.1098,  2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687,
                                    2.0639, 2.0595,  2.0555, 2.0518, 2.0484, 2.0452, 2.0423};
  if (df <= 0) return kNaN;
  if (df <= 30) return kTable[df];
  // Cornish–Fisher expansion of the t quantile around the normal one.
  const double z = 1.959963984540054;
  const double n = double(df);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4.0 * n) + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n) +
         (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n * n * n);
}

Estimate MeanEstimate(const std::vector<double>& x) {
  Estimate e;
  e.n = int64_t(x.size());
  if (x.empty()) {
    e.value = e.lo = e.hi = kNaN;
    return e;
  }
  double sum = 0.0;
  for (double v : x) sum += v;
  const double mean = sum / double(x.size());
  e.value = mean;
  if (x.size() == 1) {
    e.lo = e.hi = mean;
    return e;
  }
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  const double sd = std::sqrt(ss / double(x.size() - 1));
  const double half = StudentT975(int64_t(x.size()) - 1) * sd / std::sqrt(double(x.size()));
  e.lo = mean - half;
  e.hi = mean + half;
  return e;
}

Estimate BootstrapEstimate(size_t n, const std::function<double(const std::vector<size_t>&)>& stat,
                           int resamples, uint64_t seed) {
  Estimate e;
  e.n = int64_t(n);
  std::vector<size_t> idx(n);
  for (size_t i = 0; i < n; ++i) idx[i] = i;
  e.value = n > 0 ? stat(idx) : kNaN;
  if (n == 0 || resamples <= 0) {
    e.lo = e.hi = n > 0 ? e.value : kNaN;
    return e;
  }
  uint64_t s = seed;
  std::vector<double> vals;
  vals.reserve(size_t(resamples));
  for (int r = 0; r < resamples; ++r) {
    for (size_t i = 0; i < n; ++i) idx[i] = size_t(SplitMix(&s) % n);
    const double v = stat(idx);
    if (std::isfinite(v)) vals.push_back(v);
  }
  if (vals.empty()) {
    e.lo = e.hi = kNaN;
    return e;
  }
  e.lo = Percentile(&vals, 0.025);
  e.hi = Percentile(&vals, 0.975);
  return e;
}

}  // namespace eval
}  // namespace navsafe
