#pragma once
// The micro-benchmarks' sensor inputs: a precomputed table, so the timed loop holds only the step.

#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "homeo/core/rng.h"

namespace homeo_bench {

/// `count` sensor vectors of size n, entries uniform in [-bound, bound).
inline std::vector<Eigen::VectorXd> MakeInputs(int n, int count, std::uint64_t seed, double bound) {
  homeo::Rng rng(seed);
  std::vector<Eigen::VectorXd> inputs(static_cast<std::size_t>(count), Eigen::VectorXd(n));
  for (auto& x : inputs)
    for (int i = 0; i < n; ++i) x(i) = rng.Uniform(-bound, bound);
  return inputs;
}

}  // namespace homeo_bench
