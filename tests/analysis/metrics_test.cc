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
  g.Add(5.0, 5.0);   // clamped into the same corner cell
  g.Add(-1.0, 0.1);  // clamped into (0, 0)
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

// Coverage and path length on synthetic paths (thesis Sec 4.5.1 metrics): a 20×20 grid of 2 m
// cells over a 40 m arena, fed at 100 Hz.
namespace {
struct Track {
  GridCoverage grid{-20, 20, 20, -20, 20, 20};
  PathLength path;
  void Add(double x, double y) {
    grid.Add(x, y);
    path.Add(x, y);
  }
};
}  // namespace

TEST(RoverMetrics, StraightLine) {
  Track t;
  for (int i = 0; i <= 1000; ++i) t.Add(-9.0 + 18.0 * i / 1000.0, 0.5);  // x from -9 to 9 at y = 0.5
  EXPECT_NEAR(t.path.Value(), 18.0, 1e-9);
  EXPECT_EQ(t.grid.VisitedCells(), 10);  // cells [-10,-8) ... [8,10) in one row
}

TEST(RoverMetrics, Circle) {
  Track t;
  const double r = 5.0;
  for (int i = 0; i <= 100000; ++i) {
    const double a = 2 * kPi * i / 100000.0;
    t.Add(r * std::cos(a) + 0.1, r * std::sin(a) + 0.1);  // off the grid lines
  }
  EXPECT_NEAR(t.path.Value(), 2 * kPi * r, 1e-3);
  // Cells crossed by a circle of radius 5 centred just off a grid corner: 5 per quadrant (the
  // arc runs through the 2-m cells at radius 4-6 from the corner; counted independently in Python
  // as floor((x + 20) / 2), floor((y + 20) / 2) over the same points).
  EXPECT_EQ(t.grid.VisitedCells(), 20);
}

TEST(RoverMetrics, PathAlongACellBoundaryCountsOneSideOnly) {
  Track t;
  for (int i = 0; i <= 1000; ++i) t.Add(-3.9 + 7.8 * i / 1000.0, 2.0);  // exactly on y = 2
  EXPECT_NEAR(t.path.Value(), 7.8, 1e-9);
  EXPECT_EQ(t.grid.VisitedCells(), 4);  // the boundary belongs to the upper row only
}

TEST(RoverMetrics, LeavingAndReenteringACellCountsItOnce) {
  Track t;
  for (int k = 0; k < 5; ++k) {
    for (int i = 0; i <= 100; ++i) t.Add(1.0 + 2.0 * i / 100.0, 1.0);  // cell (0,0) -> (1,0)
    for (int i = 0; i <= 100; ++i) t.Add(3.0 - 2.0 * i / 100.0, 1.0);  // and back
  }
  EXPECT_EQ(t.grid.VisitedCells(), 2);
  EXPECT_NEAR(t.path.Value(), 20.0, 1e-9);
  EXPECT_DOUBLE_EQ(t.grid.Fraction(), 2.0 / 400.0);
}

TEST(StillShare, CountsTheStepsShorterThanTheThreshold) {
  StillShare s(0.01);
  EXPECT_TRUE(std::isnan(s.Value()));
  s.Add(0, 0);
  EXPECT_TRUE(std::isnan(s.Value()));
  s.Add(0.005, 0);    // still
  s.Add(0.5, 0);      // moved
  s.Add(0.5, 0.009);  // still
  s.Add(0.5, 0.03);   // moved 0.021
  EXPECT_DOUBLE_EQ(s.Value(), 0.5);
  s.Add(std::nan(""), 0);  // skipped
  EXPECT_DOUBLE_EQ(s.Value(), 0.5);
}

TEST(StillShare, ABodyAtRestIsStuckAndOneDrivingIsNot) {
  StillShare rest(0.0002), drive(0.0002);
  for (int k = 0; k < 100; ++k) {
    rest.Add(1e-6 * (k % 2), 0);      // jitter of a micrometre
    drive.Add(0.003 * k, 0.001 * k);  // ≈ 0.3 m/s at 100 Hz
  }
  EXPECT_DOUBLE_EQ(rest.Value(), 1.0);
  EXPECT_DOUBLE_EQ(drive.Value(), 0.0);
}

TEST(FullTurns, CountsEachDirectionSeparately) {
  FullTurns t;
  for (int i = 0; i <= 400; ++i) t.Add(Wrap(0.05 * i));       // +20 rad: 3 turns with θ increasing
  for (int i = 1; i <= 300; ++i) t.Add(Wrap(20 - 0.05 * i));  // −15 rad: 2 turns back
  EXPECT_EQ(t.Value(), 5);
  EXPECT_EQ(t.Positive(), 3);
  EXPECT_EQ(t.Negative(), 2);
}
