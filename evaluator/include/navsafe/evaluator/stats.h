// Confidence intervals for the evaluator's aggregates. Pure functions;
// thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace navsafe {
namespace eval {

struct Interval {
  double lo = 0.0;
  double hi = 0.0;
};

// A mean (or rate) with its 95% interval and the number of observations.
// n == 0: value, lo, hi are NaN.
struct Estimate {
  double value = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  int64_t n = 0;
};

// Wilson score interval of `successes` out of `n` at normal quantile z
// (1.959964 = 95%). n == 0 gives NaN bounds.
Interval WilsonInterval(int64_t successes, int64_t n, double z = 1.959963984540054);
// Rate successes/n with its Wilson interval.
Estimate RateEstimate(int64_t successes, int64_t n);

// Two-sided 97.5% quantile of Student's t with `df` degrees of freedom
// (exact table up to 30, Cornish–Fisher expansion above; |error| < 1e-4).
double StudentT975(int64_t df);

// Sample mean with the t interval (mean ± t·s/√n). n == 1: the interval is
// the point. n == 0: NaN.
Estimate MeanEstimate(const std::vector<double>& x);

// Percentile bootstrap: resamples the indices 0..n-1 with replacement
// `resamples` times (deterministic in `seed`), calls `stat` on each resample
// and returns the 2.5/97.5% percentiles of the finite results, with `point`
// (the statistic on the original sample) as value.
Estimate BootstrapEstimate(size_t n, const std::function<double(const std::vector<size_t>&)>& stat,
                           int resamples, uint64_t seed);

}  // namespace eval
}  // namespace navsafe
