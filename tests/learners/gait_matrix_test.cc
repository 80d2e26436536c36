// Reward-weighted correlation learning of a gait matrix (thesis Sec 5.4, eqs 5.19–5.21;
// docs/gait-matrix.md): the sliding correlations and their index order (U16), the reward filter
// and its 0/0 guard (U17), the slow average (eq 5.21), the closed-loop gain, and the designed
// tripod matrix for the hexapod (U18), each against a known answer.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <iostream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/gait_matrix.h"
#include "homeo/learners/model.h"

using namespace homeo;
using namespace homeo::learners;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kPi = std::numbers::pi;

MatrixXd Rotation08() {  // Q = [[0.8, −0.6], [0.6, 0.8]]
  MatrixXd q(2, 2);
  q << 0.8, -0.6, 0.6, 0.8;
  return q;
}

VectorXd WhiteNormal(Rng& rng, int n) {
  VectorXd x(n);
  for (int i = 0; i < n; ++i) x[i] = rng.Normal();
  return x;
}

double MaxAbs(const MatrixXd& a) { return a.cwiseAbs().maxCoeff(); }

// Spectral radius by an independent route (the complex solver) from the one under test.
double RadiusComplex(const MatrixXd& w) {
  Eigen::ComplexEigenSolver<MatrixXd> es(w, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

// Phase of leg 0's (up/down, front/back) pair in that plane.
double Phase(const VectorXd& x) { return std::atan2(x[FrontBackIndex(0)], x[UpDownIndex(0)]); }

double WrapPi(double a) { return std::remainder(a, 2 * kPi); }

}  // namespace

// U16: white unit-variance x ∈ R², y = Qx. Eq 5.19 with rows = motors returns Q itself; the
// transposed convention would return Qᵀ, whose off-diagonals have the wrong sign.
TEST(GaitMatrix, U16CorrelationRecoversTheRotationWithRowsAsMotors) {
  Rng rng(16);
  const MatrixXd q = Rotation08();
  CorrelationEstimator est(2, 2, 1e4);
  for (int t = 0; t < 100000; ++t) {
    const VectorXd x = WhiteNormal(rng, 2);
    est.Update(x, q * x, 0.0);
  }
  const MatrixXd w = est.Correlation();
  std::cout << "U16 learned W:\n" << w << "\n";
  ASSERT_EQ(w.rows(), 2);
  ASSERT_EQ(w.cols(), 2);
  EXPECT_LT(MaxAbs(w - q), 0.02);
  EXPECT_GT(w(1, 0), 0.5);   // motor 1 ← sensor 0: +0.6
  EXPECT_LT(w(0, 1), -0.5);  // motor 0 ← sensor 1: −0.6
  // What the check above rejects: a transposed estimate misses Q by 1.2 off the diagonal.
  EXPECT_GT(MaxAbs(w.transpose() - q), 1.0);
}

// n ≠ m pins the shape m × n and which index is which: y_0 = x_2, y_1 = −x_0, x_1 unused.
TEST(GaitMatrix, CorrelationIsMotorsBySensors) {
  Rng rng(3);
  CorrelationEstimator est(3, 2, 2000);
  VectorXd y(2);
  for (int t = 0; t < 40000; ++t) {
    const VectorXd x = WhiteNormal(rng, 3);
    y << x[2], -x[0];
    est.Update(x, y, 1.0);
  }
  const MatrixXd w = est.Correlation();
  ASSERT_EQ(w.rows(), 2);
  ASSERT_EQ(w.cols(), 3);
  MatrixXd expect(2, 3);
  expect << 0, 0, 1, -1, 0, 0;
  std::cout << "2 x 3 correlation:\n" << w << "\n";
  EXPECT_LT(MaxAbs(w - expect), 0.06);
  EXPECT_NEAR(w(0, 2), 1.0, 1e-9);  // an exact linear relation: correlation 1 up to rounding
  EXPECT_NEAR(w(1, 0), -1.0, 1e-9);
}

// The centring (the inner means include the current step) and every moment, by hand, with
// τ_W = 2 (α = ½), n = m = 1 and three steps (x, y, r) = (1, 2, 0.5), (−1, 0, −1), (3, 1, 1).
TEST(GaitMatrix, MomentsFollowTheDocumentedRecursion) {
  CorrelationEstimator est(1, 1, 2.0);
  auto step = [&](double x, double y, double r) { est.Update(VectorXd::Constant(1, x), VectorXd::Constant(1, y), r); };
  step(1, 2, 0.5);
  EXPECT_DOUBLE_EQ(est.MeanX()[0], 0.5);
  EXPECT_DOUBLE_EQ(est.VarX()[0], 0.125);  // x̃ = 1 − 0.5 (the updated mean), ½·0.25
  EXPECT_DOUBLE_EQ(est.VarRewardPlus(), 0.03125);
  EXPECT_DOUBLE_EQ(est.RewardCovariance()(0, 0), 0.125);
  step(-1, 0, -1);
  EXPECT_DOUBLE_EQ(est.MeanRewardPlus(), 0.125);  // r⁺ = 0
  EXPECT_DOUBLE_EQ(est.VarX()[0], 0.34375);
  EXPECT_DOUBLE_EQ(est.Covariance()(0, 0), 0.3125);
  EXPECT_DOUBLE_EQ(est.RewardCovariance()(0, 0), 0.0625);
  step(3, 1, 1);
  EXPECT_EQ(est.Steps(), 3);
  EXPECT_DOUBLE_EQ(est.MeanX()[0], 1.375);
  EXPECT_DOUBLE_EQ(est.MeanY()[0], 0.75);
  EXPECT_DOUBLE_EQ(est.MeanRewardPlus(), 0.5625);
  EXPECT_DOUBLE_EQ(est.VarX()[0], 1.4921875);
  EXPECT_DOUBLE_EQ(est.VarY()[0], 0.21875);
  EXPECT_DOUBLE_EQ(est.VarRewardPlus(), 0.107421875);
  EXPECT_DOUBLE_EQ(est.Covariance()(0, 0), 0.359375);
  EXPECT_DOUBLE_EQ(est.RewardCovariance()(0, 0), 0.234375);
  const double sxy = std::sqrt(0.21875 * 1.4921875);
  EXPECT_NEAR(est.Correlation()(0, 0), 0.359375 / sxy, 1e-15);
  EXPECT_NEAR(est.RewardWeighted(RewardWeighting::kAsPrinted)(0, 0),
              0.234375 / (std::sqrt(0.107421875) * sxy + CorrelationEstimator::kEpsilon), 1e-15);
  EXPECT_NEAR(est.RewardWeighted(RewardWeighting::kRewardWeightedCorr)(0, 0), 0.234375 / (0.5625 * sxy), 1e-15);
  est.Reset();
  EXPECT_EQ(est.Steps(), 0);
  EXPECT_EQ(est.VarX()[0], 0.0);
  EXPECT_EQ(est.RewardCovariance()(0, 0), 0.0);
}

// U17: half the steps y = Qx with r = +1, the other half y = Qᵀx with r = −1. Eq 5.19 sees the
// average (Q + Qᵀ)/2 = 0.8·I; the reward filter keeps only the rewarded rotation: numerator
// ½Q, denominator sd(r⁺) = ½ with unit sds of x and y.
TEST(GaitMatrix, U17RewardFilterRecoversTheRewardedRotation) {
  Rng rng(17);
  const MatrixXd q = Rotation08();
  CorrelationEstimator est(2, 2, 1e4);
  for (int t = 0; t < 100000; ++t) {
    const VectorXd x = WhiteNormal(rng, 2);
    if (rng.Uniform01() < 0.5)
      est.Update(x, q * x, +1.0);
    else
      est.Update(x, q.transpose() * x, -1.0);
  }
  const MatrixXd c = est.Correlation();
  const MatrixXd p = est.RewardWeighted(RewardWeighting::kAsPrinted);
  const MatrixXd rw = est.RewardWeighted(RewardWeighting::kRewardWeightedCorr);
  std::cout << "U17 eq 5.19:\n" << c << "\neq 5.20 as printed:\n" << p << "\nreward-weighted corr:\n" << rw << "\n";
  EXPECT_LT(MaxAbs(c - 0.8 * MatrixXd::Identity(2, 2)), 0.03);
  EXPECT_LT(MaxAbs(p - q), 0.03);
  EXPECT_LT(MaxAbs(rw - q), 0.03);
  EXPECT_NEAR(est.MeanRewardPlus(), 0.5, 0.03);
  EXPECT_NEAR(est.VarRewardPlus(), 0.25, 0.01);
  EXPECT_NEAR(est.RewardCovariance()(1, 0), 0.5 * 0.6, 0.02);  // the numerator ½·Q_ij
}

// U17, the guard: with r⁺ ≡ 0 eq 5.20 is 0/0 as printed; both readings return exactly 0.
TEST(GaitMatrix, U17NoPositiveRewardGivesExactlyZero) {
  Rng rng(2);
  const MatrixXd q = Rotation08();
  CorrelationEstimator est(2, 2, 100);
  MatrixXd w(2, 2);
  for (auto mode : {RewardWeighting::kAsPrinted, RewardWeighting::kRewardWeightedCorr}) {
    est.RewardWeighted(mode, w);  // before any step
    EXPECT_TRUE((w.array() == 0.0).all());
  }
  EXPECT_TRUE((est.Correlation().array() == 0.0).all());
  for (int t = 0; t < 5000; ++t) {
    const VectorXd x = WhiteNormal(rng, 2);
    est.Update(x, q * x, t % 2 == 0 ? -1.0 : 0.0);
  }
  for (auto mode : {RewardWeighting::kAsPrinted, RewardWeighting::kRewardWeightedCorr}) {
    est.RewardWeighted(mode, w);
    EXPECT_TRUE(w.allFinite());
    EXPECT_TRUE((w.array() == 0.0).all()) << w;
  }
  EXPECT_GT(MaxAbs(est.Correlation()), 0.5);  // the data are there; only the reward is missing
  // A constant positive reward: as printed the denominator's sd(r⁺) decays to 0 while the
  // numerator stays ½·C, so without the guard the matrix would grow without bound. Once the
  // variance of r⁺ is below ε the as-printed reading is exactly 0; the reward-weighted
  // correlation is the plain correlation (every step weighs ½).
  CorrelationEstimator steady(2, 2, 10);
  for (int t = 0; t < 2000; ++t) {
    const VectorXd x = WhiteNormal(rng, 2);
    steady.Update(x, q * x, 0.5);
  }
  ASSERT_LT(steady.VarRewardPlus(), CorrelationEstimator::kEpsilon);
  EXPECT_TRUE((steady.RewardWeighted(RewardWeighting::kAsPrinted).array() == 0.0).all());
  EXPECT_LT(MaxAbs(steady.RewardWeighted(RewardWeighting::kRewardWeightedCorr) - steady.Correlation()), 1e-12);
  EXPECT_GT(MaxAbs(steady.Correlation()), 0.5);
}

// Eq 5.21 from W̄(0) = 0 towards a constant W: W̄(k) = (1 − (1 − ε_W)^k)·W.
TEST(GaitMatrix, MatrixAverageFollowsEq521) {
  MatrixXd target(2, 3);
  target << 1, -2, 0.5, 3, 0, -1;
  MatrixAverage avg(2, 3);
  EXPECT_EQ(avg.EpsW(), 0.01);
  EXPECT_TRUE((avg.Value().array() == 0.0).all());
  avg.Update(target);
  EXPECT_LT(MaxAbs(avg.Value() - 0.01 * target), 1e-15);
  for (int k = 2; k <= 300; ++k) avg.Update(target);
  EXPECT_LT(MaxAbs(avg.Value() - (1 - std::pow(0.99, 300)) * target), 1e-12);
  // From a given start, one step with ε_W = 0.25; ε_W = 1 copies.
  MatrixAverage from(MatrixXd::Constant(2, 3, 4.0), 0.25);
  from.Update(target);
  EXPECT_LT(MaxAbs(from.Value() - (0.25 * target + MatrixXd::Constant(2, 3, 3.0))), 1e-15);
  MatrixAverage copy(2, 3, 1.0);
  copy.Update(target);
  EXPECT_EQ(copy.Value(), target);
}

// The gain: spectral radius of g·W equals the target, for matrices whose radius is known and
// for a random one (checked with a different eigenvalue solver).
TEST(GaitMatrix, ClosedLoopGainSetsTheSpectralRadius) {
  MatrixXd d = MatrixXd::Zero(3, 3);
  d.diagonal() << 0.5, -2.0, 1.0;
  EXPECT_NEAR(ClosedLoopGain(d), 1.05 / 2.0, 1e-15);
  EXPECT_NEAR(SpectralRadius(0.3 * Rotation08()), 0.3, 1e-15);
  EXPECT_NEAR(ClosedLoopGain(0.3 * Rotation08(), 0.9), 3.0, 1e-12);
  EXPECT_NEAR(ClosedLoopGain(DesignedTripodMatrix(0.5, 0.2)), 2.1, 1e-12);
  Rng rng(12);
  for (int trial = 0; trial < 5; ++trial) {
    MatrixXd w(12, 12);
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j) w(i, j) = rng.Normal() * 0.1;
    for (double target : {1.05, 0.7}) {
      const double g = ClosedLoopGain(w, target);
      EXPECT_GT(g, 0.0);
      EXPECT_NEAR(RadiusComplex(g * w), target, 1e-12);
    }
  }
  EXPECT_EQ(ClosedLoopGain(MatrixXd::Zero(4, 4)), 0.0);
}

TEST(GaitMatrix, ClosedLoopClipsEachOutput) {
  MatrixXd w(3, 2);
  w << 1, 0, 0.5, -0.5, -2, 1;
  VectorXd x(2);
  x << 0.4, 0.2;
  VectorXd y;
  ClosedLoop(w, 2.0, x, y);  // g·W·x = (0.8, 0.2, −1.2)
  ASSERT_EQ(y.size(), 3);
  EXPECT_NEAR(y[0], 0.8, 1e-15);
  EXPECT_NEAR(y[1], 0.2, 1e-15);
  EXPECT_EQ(y[2], -1.0);
  ClosedLoop(w, -3.0, x, y);  // (−1.2, −0.3, 1.8)
  EXPECT_EQ(y[0], -1.0);
  EXPECT_NEAR(y[1], -0.3, 1e-15);
  EXPECT_EQ(y[2], 1.0);
}

// U18: W_D has eigenvalues ρe^{±iφ} and ten zeros.
TEST(GaitMatrix, U18DesignedMatrixEigenvalues) {
  for (auto [rho, phi] : {std::pair{1.05, 2 * kPi / 50}, std::pair{0.8, 0.3}}) {
    const MatrixXd w = DesignedTripodMatrix(rho, phi);
    ASSERT_EQ(w.rows(), 12);
    ASSERT_EQ(w.cols(), 12);
    Eigen::ComplexEigenSolver<MatrixXd> es(w, false);
    std::vector<std::complex<double>> ev(es.eigenvalues().data(), es.eigenvalues().data() + 12);
    std::sort(ev.begin(), ev.end(), [](auto a, auto b) { return std::abs(a) > std::abs(b); });
    const std::complex<double> up = std::polar(rho, phi), down = std::polar(rho, -phi);
    const bool first_up = ev[0].imag() > 0;
    EXPECT_LT(std::abs(ev[0] - (first_up ? up : down)), 1e-12) << ev[0];
    EXPECT_LT(std::abs(ev[1] - (first_up ? down : up)), 1e-12) << ev[1];
    for (int k = 2; k < 12; ++k) EXPECT_LT(std::abs(ev[k]), 1e-9) << "eigenvalue " << k << ": " << ev[k];
    EXPECT_NEAR(SpectralRadius(w), rho, 1e-12);
  }
}

// U18: x ← W_D x from a random start. After one step tripod A's legs are equal and B = −A;
// then the phase of every leg advances by φ (not −φ) and the amplitude grows by ρ per step.
TEST(GaitMatrix, U18IterationLocksTheTripodsAndAdvancesThePhase) {
  const double rho = 1.05, phi = 2 * kPi / 50;
  const MatrixXd w = DesignedTripodMatrix(rho, phi);
  Rng rng(18);
  VectorXd x = WhiteNormal(rng, 12);
  x = w * x;
  for (int l = 0; l < kHexapodLegs; ++l) {
    const double s = kTripodSigns[l];
    EXPECT_NEAR(x[UpDownIndex(l)], s * x[UpDownIndex(kFrontLeft)], 1e-12) << "leg " << l;
    EXPECT_NEAR(x[FrontBackIndex(l)], s * x[FrontBackIndex(kFrontLeft)], 1e-12) << "leg " << l;
  }
  EXPECT_NEAR(x[UpDownIndex(kMiddleRight)], x[UpDownIndex(kFrontLeft)], 1e-12);  // A
  EXPECT_NEAR(x[UpDownIndex(kRearLeft)], x[UpDownIndex(kFrontLeft)], 1e-12);     // A
  EXPECT_NEAR(x[UpDownIndex(kFrontRight)], -x[UpDownIndex(kFrontLeft)], 1e-12);  // B = −A
  EXPECT_NEAR(x[FrontBackIndex(kRearRight)], -x[FrontBackIndex(kFrontLeft)], 1e-12);
  EXPECT_GT(x.norm(), 1e-3);  // a random start has a tripod component
  for (int k = 0; k < 100; ++k) {
    const VectorXd next = w * x;
    EXPECT_NEAR(WrapPi(Phase(next) - Phase(x)), phi, 1e-12) << "step " << k;
    EXPECT_NEAR(next.norm() / x.norm(), rho, 1e-12) << "step " << k;
    x = next;
  }
}

// The project's conventions (robots/src/hexapod.cc): index 2l up/down (+ up), 2l+1 front/back
// (+ forward). A raised tripod A swings forward next, a lowered one pushes backward (stance);
// leg order FL, FR, ML, MR, RL, RR with tripods {FL, MR, RL} and {FR, ML, RR}.
TEST(GaitMatrix, DesignedMatrixUsesTheHexapodsConventions) {
  const double rho = 1.05, phi = 2 * kPi / 50;
  const MatrixXd w = DesignedTripodMatrix(rho, phi);
  const double a = rho * std::cos(phi), b = rho * std::sin(phi);
  EXPECT_NEAR(w(FrontBackIndex(kFrontLeft), UpDownIndex(kFrontLeft)), b / 6, 1e-15);
  EXPECT_NEAR(w(UpDownIndex(kFrontLeft), FrontBackIndex(kFrontLeft)), -b / 6, 1e-15);
  EXPECT_NEAR(w(UpDownIndex(kMiddleRight), UpDownIndex(kFrontLeft)), a / 6, 1e-15);
  EXPECT_NEAR(w(UpDownIndex(kFrontRight), UpDownIndex(kFrontLeft)), -a / 6, 1e-15);
  EXPECT_NEAR(w(FrontBackIndex(kRearRight), UpDownIndex(kMiddleLeft)), b / 6, 1e-15);
  VectorXd up(12);  // tripod A up, B down, every foot at the middle of its front/back range
  for (int l = 0; l < kHexapodLegs; ++l) {
    up[UpDownIndex(l)] = kTripodSigns[l];
    up[FrontBackIndex(l)] = 0;
  }
  const VectorXd next = w * up;
  for (int l : {kFrontLeft, kMiddleRight, kRearLeft}) EXPECT_GT(next[FrontBackIndex(l)], 0.1) << "raised leg " << l;
  for (int l : {kFrontRight, kMiddleLeft, kRearRight}) EXPECT_LT(next[FrontBackIndex(l)], -0.1) << "stance leg " << l;
}

// Eq 5.19 learned from the designed closed loop itself (the thesis's Fig 5.3b set-up, with an
// ideal plant x(t+1) = y(t) plus noise): the learned leg block keeps the rotation's sense and
// the tripods' anti-phase.
TEST(GaitMatrix, CorrelationOfTheDesignedLoopKeepsItsRotation) {
  const MatrixXd wd = DesignedTripodMatrix();
  const double g = ClosedLoopGain(wd, 1.05);
  EXPECT_NEAR(g, 1.0, 1e-12);
  Rng rng(53);
  CorrelationEstimator est(12, 12, 500);
  VectorXd x = 0.1 * WhiteNormal(rng, 12), y;
  for (int t = 0; t < 20000; ++t) {
    ClosedLoop(wd, g, x, y);
    est.Update(x, y, 1.0);
    x = y + 0.02 * WhiteNormal(rng, 12);
  }
  const MatrixXd w = est.Correlation();
  std::cout << "learned FL block:\n" << w.topLeftCorner(2, 2) << "\n";
  EXPECT_GT(w(FrontBackIndex(kFrontLeft), UpDownIndex(kFrontLeft)), 0.05);   // + sin φ
  EXPECT_LT(w(UpDownIndex(kFrontLeft), FrontBackIndex(kFrontLeft)), -0.05);  // − sin φ
  EXPECT_GT(w(UpDownIndex(kFrontLeft), UpDownIndex(kFrontLeft)), 0.8);
  EXPECT_LT(w(UpDownIndex(kFrontRight), UpDownIndex(kFrontLeft)), -0.8);
  EXPECT_GT(w(UpDownIndex(kMiddleRight), UpDownIndex(kFrontLeft)), 0.8);
}

TEST(GaitMatrix, ParameterErrors) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(CorrelationEstimator(0, 2), std::invalid_argument);
  EXPECT_THROW(CorrelationEstimator(2, 0), std::invalid_argument);
  EXPECT_THROW(CorrelationEstimator(2, 2, 0.5), std::invalid_argument);
  EXPECT_THROW(CorrelationEstimator(2, 2, nan), std::invalid_argument);
  EXPECT_THROW(CorrelationEstimator(2, 2, inf), std::invalid_argument);
  EXPECT_NO_THROW(CorrelationEstimator(2, 2, 1.0));
  CorrelationEstimator est(3, 2);
  EXPECT_EQ(est.TauW(), 500.0);
  EXPECT_THROW(est.Update(VectorXd::Zero(2), VectorXd::Zero(2), 0), std::invalid_argument);
  EXPECT_THROW(est.Update(VectorXd::Zero(3), VectorXd::Zero(3), 0), std::invalid_argument);
  EXPECT_EQ(est.Steps(), 0);

  EXPECT_THROW(MatrixAverage(2, 2, 0.0), std::invalid_argument);
  EXPECT_THROW(MatrixAverage(2, 2, -0.1), std::invalid_argument);
  EXPECT_THROW(MatrixAverage(2, 2, 1.5), std::invalid_argument);
  EXPECT_THROW(MatrixAverage(2, 2, nan), std::invalid_argument);
  EXPECT_THROW(MatrixAverage(0, 2), std::invalid_argument);
  EXPECT_THROW(MatrixAverage(MatrixXd::Constant(2, 2, nan)), std::invalid_argument);
  MatrixAverage avg(2, 2);
  EXPECT_THROW(avg.Update(MatrixXd::Zero(2, 3)), std::invalid_argument);

  EXPECT_THROW(ClosedLoopGain(MatrixXd(0, 0)), std::invalid_argument);
  EXPECT_THROW(ClosedLoopGain(MatrixXd::Constant(2, 2, inf)), std::invalid_argument);
  EXPECT_THROW(ClosedLoopGain(MatrixXd::Identity(2, 2), 0.0), std::invalid_argument);
  EXPECT_THROW(ClosedLoopGain(MatrixXd::Identity(2, 2), -1.0), std::invalid_argument);
  EXPECT_THROW(ClosedLoopGain(MatrixXd::Identity(2, 2), nan), std::invalid_argument);
  EXPECT_THROW(ClosedLoopGain(MatrixXd::Zero(2, 3)), std::invalid_argument);
  VectorXd y;
  EXPECT_THROW(ClosedLoop(MatrixXd::Identity(2, 2), 1.0, VectorXd::Zero(3), y), std::invalid_argument);

  EXPECT_THROW(DesignedTripodMatrix(0.0), std::invalid_argument);
  EXPECT_THROW(DesignedTripodMatrix(-1.0), std::invalid_argument);
  EXPECT_THROW(DesignedTripodMatrix(nan), std::invalid_argument);
  EXPECT_THROW(DesignedTripodMatrix(1.0, inf), std::invalid_argument);
}
