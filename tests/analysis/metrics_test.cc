#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "homeo/analysis/metrics.h"

using namespace homeo::analysis;

constexpr double kPi = std::numbers::pi;

double Wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

TEST(Mean, IgnoresNonFiniteAndIsNanWhenEmpty) {
  Mean m;
  EXPECT_TRUE(std::isnan(m.Value()));
  m.Add(std::nan(""));
  m.Add(1.0);
  m.Add(3.0);
  m.Add(INFINITY);
  EXPECT_EQ(m.Value(), 2.0);
  EXPECT_EQ(m.Count(), 2);
}

TEST(GridCoverage, CountsCellsOnceAndClampsOutside) {
  GridCoverage g(0, 1, 4, 0, 1, 4);
  g.Add(0.1, 0.1);
  g.Add(0.2, 0.2);  // same cell
  EXPECT_EQ(g.VisitedCells(), 1);
  g.Add(0.9, 0.9);
  g.Add(5.0, 5.0);    // clamped into the same corner cell
  g.Add(-1.0, 0.1);   // clamped into (0, 0)
  EXPECT_EQ(g.VisitedCells(), 2);
  EXPECT_DOUBLE_EQ(g.Fraction(), 2.0 / 16.0);
  g.Add(0.5, 0.0);  // boundary value belongs to the upper cell
  EXPECT_EQ(g.Counts()[2 * 4 + 0], 1);
}

TEST(FullTurns, CountsRotationsInOneDirection) {
  FullTurns f;
  for (int i = 0; i <= 1000; ++i) f.Add(Wrap(3.05 * 2 * kPi * i / 1000.0));  // 3.05 turns forward
  EXPECT_EQ(f.Value(), 3);
  for (int i = 0; i <= 1000; ++i) f.Add(Wrap(-2.5 * 2 * kPi * i / 1000.0));  // 2.5 back
  EXPECT_EQ(f.Value(), 5);
}

TEST(FullTurns, SwingingPastTheTopIsNotATurn) {
  FullTurns f;
  // Hanging at ±π, swinging with amplitude 1.9π around the bottom: never a full turn.
  for (int i = 0; i < 20000; ++i) f.Add(Wrap(kPi + 0.95 * kPi * std::sin(i * 0.01)));
  EXPECT_EQ(f.Value(), 0);
}

TEST(SignChanges, CountsChangesAndSkipsZeros) {
  SignChanges s;
  for (double v : {1.0, 2.0, 0.0, -1.0, -2.0, 0.0, 3.0, 3.0, -0.1}) s.Add(v);
  EXPECT_EQ(s.Value(), 3);
}
