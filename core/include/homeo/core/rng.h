#pragma once
// Reproducible random numbers: every trial owns one Rng seeded from its trial seed.
// The algorithms are fixed here (xoshiro256** seeded by splitmix64, Box-Muller normals) so a
// trial's numbers do not depend on the standard library's distribution implementations.

#include <cmath>
#include <cstdint>
#include <numbers>

namespace homeo {

/// splitmix64 step: a good 64-bit mixer, used for seeding and for deriving seeds.
inline std::uint64_t SplitMix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Mixes two 64-bit values into one (used for seed = f(study seed, trial key)).
inline std::uint64_t MixSeed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t s = a ^ (b * 0xD6E8FEB86659FD93ULL);
  SplitMix64(s);
  return SplitMix64(s);
}

/// xoshiro256** generator with explicit, portable distributions.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { Seed(seed); }

  void Seed(std::uint64_t seed) {
    std::uint64_t sm = seed;
    for (auto& w : s_) w = SplitMix64(sm);
    has_spare_ = false;
  }

  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1).
  double Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  /// Standard normal N(0, 1) (Box-Muller, spare value kept).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = Uniform01();
    while (u1 <= 0.0) u1 = Uniform01();
    const double u2 = Uniform01();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

  /// Lists the generator's whole state for a checkpoint archive (homeo/learners/state.h): the four
  /// words, then the pending Box-Muller spare and whether it is pending. `v(x)` is called once per
  /// member, for reading or for writing it.
  template <class V>
  void VisitState(V& v) {
    for (auto& w : s_) v(w);
    v(spare_);
    v(has_spare_);
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace homeo
