#pragma once
// Multi-objective analysis of a sweep (thesis Ch. 4: coverage against prediction error over
// learning-rate pairs): aggregation of repetitions, non-dominated ranks, hypervolume.

#include <cstddef>
#include <vector>

namespace homeo::analysis {

/// Mean, sample standard deviation, count and the half-width of the two-sided 95 % confidence
/// interval of the mean (Student's t with n − 1 degrees of freedom; 0 when n < 2).
struct Summary {
  double mean = 0, sd = 0, ci95 = 0;
  std::size_t n = 0;
};
Summary Summarise(const std::vector<double>& values);

/// Objective directions: +1 maximise, −1 minimise.
using Senses = std::vector<int>;

/// Pareto rank of every point (1 = non-dominated, 2 = non-dominated once rank 1 is removed, ...).
/// a dominates b if a is at least as good in every objective and better in one; equal points
/// share a rank. Two objectives: O(N log N) per front; more: O(N² k) per front.
std::vector<int> ParetoRanks(const std::vector<std::vector<double>>& points, const Senses& senses);

/// Hypervolume dominated by `points` (any ranks; dominated ones add nothing) and bounded by the
/// reference point `ref`, which must be worse than every point in every objective (points that
/// are not are ignored). Exact; two objectives O(N log N), more by slicing (for small fronts).
double Hypervolume(const std::vector<std::vector<double>>& points, const Senses& senses,
                   const std::vector<double>& ref);

/// A reference point slightly worse than the worst value of every objective: worst − 10 % of the
/// objective's range (or − 1 when the range is 0), in the direction of worse.
std::vector<double> DerivedReference(const std::vector<std::vector<double>>& points, const Senses& senses);

}  // namespace homeo::analysis
