// The inference behind `homeo check` (analysis/stats.h): t quantiles against closed forms, table
// values and Boost.Math as an independent reference; intervals, ranks and correlations against
// hand computations.

#include <gtest/gtest.h>

#include <boost/math/distributions/students_t.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "homeo/analysis/pareto.h"
#include "homeo/analysis/stats.h"

using namespace homeo::analysis;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST(IncompleteBeta, ClosedForms) {
  for (double x : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0}) {
    EXPECT_NEAR(RegularisedIncompleteBeta(1, 1, x), x, 1e-14) << x;
    EXPECT_NEAR(RegularisedIncompleteBeta(3, 1, x), x * x * x, 1e-14) << x;
    EXPECT_NEAR(RegularisedIncompleteBeta(1, 4, x), 1 - std::pow(1 - x, 4), 1e-14) << x;
  }
  EXPECT_NEAR(RegularisedIncompleteBeta(7.5, 7.5, 0.5), 0.5, 1e-14);
  EXPECT_NEAR(RegularisedIncompleteBeta(2, 3, 0.4) + RegularisedIncompleteBeta(3, 2, 0.6), 1.0, 1e-14);
  EXPECT_THROW(RegularisedIncompleteBeta(0, 1, 0.5), std::invalid_argument);
  EXPECT_THROW(RegularisedIncompleteBeta(1, 1, 1.5), std::invalid_argument);
}

TEST(StudentT, QuantileMatchesTheTablesAndClosedForms) {
  // The printed table values.
  EXPECT_NEAR(StudentTQuantile(0.975, 1), 12.706, 5e-4);
  EXPECT_NEAR(StudentTQuantile(0.975, 4), 2.776, 5e-4);
  EXPECT_NEAR(StudentTQuantile(0.975, 9), 2.262, 5e-4);
  EXPECT_NEAR(StudentTQuantile(0.975, kInf), 1.960, 5e-4);
  // Closed forms: df = 1 is Cauchy, tan(π (p − ½)); df = 2 is (2p − 1) / √(2p(1 − p)).
  for (double p : {0.6, 0.9, 0.975, 0.995, 0.9999}) {
    EXPECT_NEAR(StudentTQuantile(p, 1), std::tan(kPi * (p - 0.5)), 1e-12 * std::tan(kPi * (p - 0.5))) << p;
    EXPECT_NEAR(StudentTQuantile(p, 2), (2 * p - 1) / std::sqrt(2 * p * (1 - p)), 1e-12) << p;
  }
  EXPECT_NEAR(StudentTQuantile(0.975, kInf), 1.959963984540054, 1e-13);
  EXPECT_NEAR(StudentTQuantile(0.975, 4), 2.7764451051977987, 1e-12);
  // Symmetry and the centre.
  EXPECT_EQ(StudentTQuantile(0.5, 3), 0.0);
  EXPECT_DOUBLE_EQ(StudentTQuantile(0.025, 9), -StudentTQuantile(0.975, 9));
  EXPECT_THROW(StudentTQuantile(1.0, 3), std::invalid_argument);
  EXPECT_THROW(StudentTQuantile(0.975, 0), std::invalid_argument);
}

TEST(StudentT, QuantileAgreesWithBoostMathOverAGrid) {
  for (double df : {1.0, 1.5, 2.0, 3.532846715328467, 7.0, 30.0, 250.0, 1e5}) {
    const boost::math::students_t t(df);
    for (double p : {0.55, 0.8, 0.95, 0.975, 0.999}) {
      const double want = boost::math::quantile(t, p);
      EXPECT_NEAR(StudentTQuantile(p, df), want, 1e-11 * want) << "df " << df << " p " << p;
      EXPECT_NEAR(StudentTCdf(want, df), p, 1e-13) << "df " << df << " p " << p;
    }
  }
}

TEST(MeanInterval, StudentTHalfWidth) {
  const Interval m = MeanInterval({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(m.estimate, 3.0);
  const double half = 2.7764451051977987 * std::sqrt(2.5) / std::sqrt(5.0);
  EXPECT_NEAR(m.low, 3 - half, 1e-12);
  EXPECT_NEAR(m.high, 3 + half, 1e-12);
  // Two values: t(0.975, 1) · sd / √2 with sd = √2 · 0.5 → 12.706 · 0.5.
  const Interval two = MeanInterval({1, 2});
  EXPECT_NEAR(two.high - two.estimate, 12.706204736174698 * 0.5, 1e-10);
  EXPECT_THROW(MeanInterval({1}), std::invalid_argument);
  // Summarise uses the same quantile.
  EXPECT_NEAR(Summarise({1, 2, 3, 4, 5}).ci95, half, 1e-12);
}

TEST(Spearman, AverageRanksOfTies) {
  EXPECT_EQ(AverageRanks({10, 20, 10, 30, 40}), (std::vector<double>{1.5, 3, 1.5, 4, 5}));
  EXPECT_EQ(AverageRanks({5, 5, 5}), (std::vector<double>{2, 2, 2}));
  EXPECT_EQ(AverageRanks({3, 1, 2}), (std::vector<double>{3, 1, 2}));
}

TEST(Spearman, WithTiesAgainstAHandComputation) {
  // ranks x: 1, 2.5, 2.5, 4, 5; ranks y: 1.5, 3, 1.5, 4, 5; both means 3;
  // Σ dx·dy = 3 + 0 + 0.75 + 1 + 4 = 8.75; Σ dx² = Σ dy² = 9.5  →  ρ = 8.75 / 9.5.
  EXPECT_NEAR(Spearman({1, 2, 2, 3, 4}, {10, 20, 10, 30, 40}), 8.75 / 9.5, 1e-15);
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {1, 4, 9, 16}), 1.0);  // monotone, not linear
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {8, 4, 2, 1}), -1.0);
  EXPECT_TRUE(std::isnan(Spearman({1, 1, 1}, {1, 2, 3})));
  EXPECT_THROW(Spearman({1, 2}, {1}), std::invalid_argument);
}

TEST(FisherInterval, SpearmanStandardErrorOf1Point06) {
  // ρ = 0.5, n = 12: tanh(atanh 0.5 ± 1.959964 · 1.06 / 3).
  const Interval ci = FisherInterval(0.5, 12);
  EXPECT_DOUBLE_EQ(ci.estimate, 0.5);
  EXPECT_NEAR(ci.low, -0.14224330250099781, 1e-12);
  EXPECT_NEAR(ci.high, 0.8459757903022149, 1e-12);
  const Interval perfect = FisherInterval(-1, 5);
  EXPECT_EQ(perfect.low, -1.0);
  EXPECT_EQ(perfect.high, -1.0);
  EXPECT_THROW(FisherInterval(0.5, 3), std::invalid_argument);
}

TEST(Welch, DifferenceOfMeansWithSatterthwaiteDegreesOfFreedom) {
  // a: mean 3, s² = 2.5, n 5; b: mean 4, s² = 4, n 3.
  // se = √(0.5 + 4/3); df = (0.5 + 4/3)² / (0.5²/4 + (4/3)²/2).
  const WelchResult w = WelchInterval({1, 2, 3, 4, 5}, {2, 4, 6});
  EXPECT_DOUBLE_EQ(w.difference.estimate, -1.0);
  EXPECT_NEAR(w.se, 1.35400640077266, 1e-13);
  EXPECT_NEAR(w.df, 3.532846715328467, 1e-12);
  const double t = boost::math::quantile(boost::math::students_t(3.532846715328467), 0.975);
  EXPECT_NEAR(w.difference.low, -1 - t * w.se, 1e-10);
  EXPECT_NEAR(w.difference.high, -1 + t * w.se, 1e-10);
  EXPECT_GT(w.difference.high, 0);  // this difference is not significant
  // Constant samples: the interval is the difference itself.
  const WelchResult c = WelchInterval({2, 2}, {1, 1, 1});
  EXPECT_EQ(c.difference.low, 1.0);
  EXPECT_EQ(c.difference.high, 1.0);
  EXPECT_THROW(WelchInterval({1}, {1, 2}), std::invalid_argument);
}
