// Rng: a small, fully specified PRNG (SplitMix64-seeded xoshiro256**) with
// our own samplers, so that a seed gives bit-identical episodes on every
// platform (std::normal_distribution is implementation-defined).
// Not thread-safe: one Rng per env, passed explicitly.
#pragma once

#include <cstdint>

namespace navsafe {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }
  void Seed(uint64_t seed);

  uint64_t NextU64();
  // Uniform in [0, 1).
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n).
  uint32_t UniformInt(uint32_t n);
  // Standard normal (Box–Muller, with the spare cached).
  double Normal();
  double Normal(double mean, double std) { return mean + std * Normal(); }

  // Full state, for checkpoints.
  struct State {
    uint64_t s[4];
    double spare;
    bool has_spare;
  };
  State GetState() const;
  void SetState(const State& st);

 private:
  uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// SplitMix64 finaliser: derives independent seeds (e.g. per env, per episode).
uint64_t MixSeed(uint64_t a, uint64_t b);

}  // namespace navsafe
