// Pareto ranks, hypervolume and aggregation on known sets.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "homeo/analysis/pareto.h"
#include "homeo/core/rng.h"

using namespace homeo::analysis;
using P = std::vector<std::vector<double>>;

// Coverage (maximise) against prediction error (minimise).
const Senses kMaxMin = {+1, -1};

TEST(Pareto, OnePointIsItsOwnFront) {
  EXPECT_EQ(ParetoRanks({{3, 1}}, kMaxMin), (std::vector<int>{1}));
  EXPECT_TRUE(ParetoRanks({}, kMaxMin).empty());
}

TEST(Pareto, AllDominatedButOne) {
  // (10, 0.1) beats every other point in both objectives.
  const P p = {{5, 0.5}, {10, 0.1}, {4, 0.6}, {9, 0.2}};
  const auto r = ParetoRanks(p, kMaxMin);
  EXPECT_EQ(r[1], 1);
  EXPECT_EQ(r[3], 2);
  EXPECT_EQ(r[0], 3);
  EXPECT_EQ(r[2], 4);
}

TEST(Pareto, TradeOffFrontTiesAndDuplicates) {
  const P p = {
      {10, 0.5},  // front: most coverage
      {6, 0.2},   // front
      {2, 0.1},   // front: least error
      {6, 0.2},   // duplicate of a front point: same rank
      {6, 0.3},   // same coverage, worse error: dominated by {6, 0.2}
      {10, 0.6},  // same coverage as the best, worse error: dominated
      {1, 0.1},   // same error as {2, 0.1}, less coverage: dominated
      {5, 0.4},   // dominated by {6, 0.2}, and still by {6, 0.3} in the second front: rank 3
  };
  const auto r = ParetoRanks(p, kMaxMin);
  EXPECT_EQ(r, (std::vector<int>{1, 1, 1, 1, 2, 2, 2, 3}));
}

TEST(Pareto, ThreeObjectives) {
  const Senses s = {+1, -1, +1};
  const P p = {{1, 1, 1}, {2, 2, 0}, {0, 0, 0}, {1, 1, 0}, {1, 2, 1}};
  // {1,1,0} is dominated by {1,1,1}; {1,2,1} by {1,1,1}; the others are mutually non-dominated.
  EXPECT_EQ(ParetoRanks(p, s), (std::vector<int>{1, 1, 1, 2, 2}));
}

TEST(Pareto, TwoObjectiveSweepAgreesWithThePairwiseDefinition) {
  homeo::Rng rng(3);
  P p;
  for (int i = 0; i < 300; ++i) p.push_back({std::round(rng.Uniform(0, 20)), std::round(rng.Uniform(0, 20))});
  const auto fast = ParetoRanks(p, kMaxMin);
  // The same points with a constant third objective go through the general O(N² k) path.
  P p3 = p;
  for (auto& q : p3) q.push_back(0.0);
  EXPECT_EQ(fast, ParetoRanks(p3, {+1, -1, +1}));
}

TEST(Hypervolume, KnownAreasAndVolumes) {
  // Maximise coverage, minimise error, reference (0, 1): rectangles 10×0.5 ∪ 6×0.8 ∪ 2×0.9.
  const P p = {{10, 0.5}, {6, 0.2}, {2, 0.1}, {5, 0.4}};
  EXPECT_DOUBLE_EQ(Hypervolume(p, kMaxMin, {0, 1}), 10 * 0.5 + 6 * 0.3 + 2 * 0.1);
  EXPECT_DOUBLE_EQ(Hypervolume({{10, 0.5}}, kMaxMin, {0, 1}), 5.0);
  EXPECT_DOUBLE_EQ(Hypervolume({}, kMaxMin, {0, 1}), 0.0);
  EXPECT_DOUBLE_EQ(Hypervolume({{-1, 0.5}}, kMaxMin, {0, 1}), 0.0);  // not better than the reference
  // Three objectives, all minimised, reference (1, 1, 1): two boxes of 0.5³ overlapping in 0.5²·0.25.
  const Senses s3 = {-1, -1, -1};
  EXPECT_DOUBLE_EQ(Hypervolume({{0.5, 0.5, 0.5}}, s3, {1, 1, 1}), 0.125);
  EXPECT_NEAR(Hypervolume({{0.5, 0.5, 0.5}, {0.5, 0.5, 0.75}}, s3, {1, 1, 1}), 0.125, 1e-15);
  EXPECT_NEAR(Hypervolume({{0, 0.5, 0.5}, {0.5, 0, 0.5}}, s3, {1, 1, 1}), 0.25 + 0.25 - 0.125, 1e-15);
  // Against Monte Carlo on a random 3-D set.
  homeo::Rng rng(5);
  P q;
  for (int i = 0; i < 12; ++i) q.push_back({rng.Uniform(0, 1), rng.Uniform(0, 1), rng.Uniform(0, 1)});
  const double exact = Hypervolume(q, s3, {1, 1, 1});
  int hits = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Uniform(0, 1), y = rng.Uniform(0, 1), z = rng.Uniform(0, 1);
    for (const auto& a : q)
      if (a[0] <= x && a[1] <= y && a[2] <= z) {
        ++hits;
        break;
      }
  }
  EXPECT_NEAR(exact, static_cast<double>(hits) / n, 0.005);
}

TEST(Hypervolume, DerivedReferenceIsWorseThanEveryPoint) {
  const P p = {{10, 0.5}, {6, 0.2}, {2, 0.1}};
  const auto ref = DerivedReference(p, kMaxMin);
  EXPECT_DOUBLE_EQ(ref[0], 2 - 0.8);
  EXPECT_DOUBLE_EQ(ref[1], 0.5 + 0.04);
  EXPECT_GT(Hypervolume(p, kMaxMin, ref), 0.0);
}

TEST(Summary, MeanSdAndStudentTConfidenceInterval) {
  const Summary s = Summarise({1, 2, 3, 4, 5});
  EXPECT_EQ(s.n, 5u);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_NEAR(s.sd, std::sqrt(2.5), 1e-15);
  EXPECT_NEAR(s.ci95, 2.7764451051977987 * std::sqrt(2.5) / std::sqrt(5.0), 1e-12);  // t(0.975, 4)
  const Summary one = Summarise({7});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.mean, 7);
  EXPECT_EQ(one.ci95, 0.0);
  EXPECT_EQ(Summarise({}).n, 0u);
}
