// The reference simulator's controller options (docs/equations.md "Damping", "Cause-aware model
// update", "Learning start"): each checked against a one-step hand computation, and the
// time-loop error exposed for the trial's `tle` metric.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "homeo/core/rng.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"

namespace homeo::learners {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

HomeokineticParams Params(int n, int m) {
  HomeokineticParams p;
  p.n = n;
  p.m = m;
  p.clip_c = 0.0;  // no clipping: the hand computations below are exact
  p.clip_a = 0.0;
  return p;
}

// Runs two steps of `ctl` with sensors x0 then x1 and returns the motor command of the first.
VectorXd TwoSteps(HomeokineticController& ctl, const VectorXd& x0, const VectorXd& x1) {
  VectorXd y0, y1;
  ctl.Step(x0, y0);
  ctl.Step(x1, y1);
  return y0;
}

TEST(ModelDamping, PullsAToItsInitialValueWithTheCubeAndDecaysSAndB) {
  LinearModelParams p;
  p.eps_a = 0.5;
  p.a_init = 1.0;
  p.extended = true;
  p.s_init = 0.05;
  p.clip = 0.0;
  p.damping = 0.01;
  auto model = MakeLinearModel(p, 2, 2);
  // ξ = 0: only the damping acts. A = I, S = 0.05·I, b = 0 at the start.
  const VectorXd zero = VectorXd::Zero(2);
  model->Learn(zero, zero, zero, zero);
  auto get = [&](const char* name) -> MatrixXd {
    for (const auto& nm : model->Parameters())
      if (nm.name == name) return *nm.value;
    ADD_FAILURE() << name;
    return {};
  };
  EXPECT_EQ(get("model/A"), MatrixXd::Identity(2, 2));  // no deviation, no pull
  EXPECT_TRUE(get("model/S").isApprox(0.05 * (1 - 10 * 0.01) * MatrixXd::Identity(2, 2), 1e-15));
  // With a prediction error the gradient step comes first, then the pull of the cube on A.
  VectorXd xi(2), y(2);
  xi << 0.4, -0.2;
  y << 1.0, 0.5;
  const MatrixXd a_before = get("model/A");
  const MatrixXd b_before = get("model/b");
  model->Learn(zero, y, zero, xi);
  MatrixXd a_ref = a_before + p.eps_a * xi * y.transpose();
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const double dev = (i == j ? 1.0 : 0.0) - a_ref(i, j);
      a_ref(i, j) += p.damping * dev * dev * dev;
    }
  EXPECT_TRUE(get("model/A").isApprox(a_ref, 1e-15));
  EXPECT_TRUE(get("model/b").isApprox(b_before + p.eps_a * xi - p.damping * b_before, 1e-15));
}

TEST(ModelDamping, ZeroDampingIsTheUndampedRuleExactly) {
  LinearModelParams p;
  p.extended = true;
  auto plain = MakeLinearModel(p, 3, 2);
  p.damping = 0.0;
  auto zero = MakeLinearModel(p, 3, 2);
  VectorXd x(3), y(2), xi(3);
  x << 0.1, -0.2, 0.3;
  y << 0.5, -0.7;
  xi << 0.01, 0.02, -0.03;
  for (int k = 0; k < 5; ++k) {
    plain->Learn(x, y, x, xi);
    zero->Learn(x, y, x, xi);
  }
  for (std::size_t i = 0; i < plain->Parameters().size(); ++i)
    EXPECT_EQ(*plain->Parameters()[i].value, *zero->Parameters()[i].value);
}

TEST(ControllerDamping, PullsCTowardsCNativeWithTheCube) {
  // With ε_C tiny the gradient step is negligible next to the damping; compare with and without.
  HomeokineticParams p = Params(2, 2);
  p.eps_c = 1e-12;
  p.eps_a = 0.0;
  p.c_init = 0.5;
  HomeokineticController undamped(p);
  p.damping = 0.01;
  p.c_native = 1.2;
  HomeokineticController damped(p);
  VectorXd x0(2), x1(2);
  x0 << 0.1, 0.2;
  x1 << 0.3, -0.1;
  TwoSteps(undamped, x0, x1);
  TwoSteps(damped, x0, x1);
  MatrixXd ref = undamped.C();
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const double dev = (i == j ? 1.2 : 0.0) - ref(i, j);
      ref(i, j) += 0.01 * dev * dev * dev;
    }
  EXPECT_TRUE(damped.C().isApprox(ref, 1e-14));
  EXPECT_GT(damped.C()(0, 0), undamped.C()(0, 0));  // pulled up towards 1.2
}

TEST(CauseAware, TheModelLearnsFromTheCommandThatExplainsTheSensors) {
  // n = m, A = I: M_y⁺ξ = ξ (up to λ), so ŷ = y + c·ξ and ΔA = ε_A ξ ŷᵀ.
  HomeokineticParams p = Params(3, 3);
  p.eps_c = 0.0;  // C fixed, so y_0 is known
  p.eps_a = 0.2;
  p.pinv_lambda = 0.0;
  p.cause_aware = 0.5;
  HomeokineticController ctl(p);
  VectorXd x0(3), x1(3);
  x0 << 0.2, -0.1, 0.05;
  x1 << 0.3, 0.4, -0.2;
  const VectorXd y0 = TwoSteps(ctl, x0, x1);
  const VectorXd xi = x1 - y0;  // x̂_1 = A y_0 + b = y_0
  const VectorXd yhat = y0 + 0.5 * xi;
  const MatrixXd a_ref = MatrixXd::Identity(3, 3) + 0.2 * xi * yhat.transpose();
  EXPECT_TRUE(ctl.A().isApprox(a_ref, 1e-13)) << ctl.A() << "\n---\n" << a_ref;
  // Off: the plain rule ΔA = ε_A ξ yᵀ.
  p.cause_aware = 0.0;
  HomeokineticController plain(p);
  TwoSteps(plain, x0, x1);
  EXPECT_TRUE(plain.A().isApprox(MatrixXd::Identity(3, 3) + 0.2 * xi * y0.transpose(), 1e-13));
}

TEST(CauseAware, UsesTheLeastSquaresInverseOfANonSquareModel) {
  // n = 2 sensors, m = 1 motor: the least-squares inverse (AᵀA)⁻¹Aᵀ of a column A.
  HomeokineticParams p = Params(2, 1);
  p.eps_c = 0.0;
  p.eps_a = 0.1;
  p.pinv_lambda = 0.0;
  p.cause_aware = 1.0;
  HomeokineticController ctl(p);
  // A₀ = a_init·I (2×1) = (1, 0)ᵀ: M_y⁺ξ = ξ₁.
  VectorXd x0(2), x1(2);
  x0 << 0.3, 0.1;
  x1 << 0.5, -0.4;
  const VectorXd y0 = TwoSteps(ctl, x0, x1);
  VectorXd xhat(2);
  xhat << y0(0), 0.0;
  const VectorXd xi = x1 - xhat;
  const double yhat = y0(0) + xi(0);
  MatrixXd a_ref(2, 1);
  a_ref << 1.0, 0.0;
  a_ref += 0.1 * xi * yhat;
  EXPECT_TRUE(ctl.A().isApprox(a_ref, 1e-13)) << ctl.A();
}

TEST(LearnStart, NothingLearnsBeforeItAndBothLearnAfter) {
  HomeokineticParams p = Params(2, 2);
  p.learn_start_steps = 3;  // steps 0, 1, 2 do not learn; step 3 learns from the transition 2 → 3
  HomeokineticController ctl(p);
  const HomeokineticController fresh(p);
  VectorXd x(2), y;
  for (int k = 0; k < 3; ++k) {
    x << 0.1 * k, -0.2 + 0.05 * k;
    ctl.Step(x, y);
    EXPECT_EQ(ctl.C(), fresh.C()) << "step " << k;
    EXPECT_EQ(ctl.A(), fresh.A()) << "step " << k;
    if (k > 0) {
      EXPECT_TRUE(std::isfinite(ctl.PredictionError())) << "the error is measured before learning";
    }
  }
  x << 0.4, 0.3;
  ctl.Step(x, y);
  EXPECT_NE(ctl.C(), fresh.C());
  EXPECT_NE(ctl.A(), fresh.A());
}

TEST(TimeLoopError, IsEtaSquaredAndEqualsThePredictionErrorWhereLIsTheIdentity) {
  // C = A = I, h = b = 0 and x_0 = 0: G' = I at the update point, so L = I and η = ξ (λ → 0).
  HomeokineticParams p = Params(3, 3);
  p.pinv_lambda = 0.0;
  HomeokineticController ctl(p);
  EXPECT_TRUE(std::isnan(ctl.TimeLoopError()));
  VectorXd x0 = VectorXd::Zero(3), x1(3), y;
  x1 << 0.1, -0.3, 0.2;
  ctl.Step(x0, y);
  EXPECT_TRUE(std::isnan(ctl.TimeLoopError())) << "no update yet";
  ctl.Step(x1, y);
  EXPECT_DOUBLE_EQ(ctl.TimeLoopError(), ctl.signals().eta.squaredNorm());
  EXPECT_NEAR(ctl.TimeLoopError(), ctl.PredictionError(), 1e-15);
  EXPECT_NEAR(ctl.TimeLoopError(), x1.squaredNorm(), 1e-15);
  // Where L = 2·I (C = 2·I at x = 0), η = ξ/2 and the time-loop error is a quarter of ‖ξ‖².
  p.c_init = 2.0;
  HomeokineticController twice(p);
  twice.Step(x0, y);
  twice.Step(x1, y);
  EXPECT_NEAR(twice.TimeLoopError(), 0.25 * twice.PredictionError(), 1e-15);
}

TEST(ThesisModels, RlsStepScaledByEpsAKeepsThePlainCorrelationUpdate) {
  // One learning step from the same state: the scaled model's step is eps_a times the plain one,
  // and both update P identically.
  RlsModelParams p;
  p.forgetting = 1.0;
  p.delta = 0.001;
  auto plain = MakeRlsModel(p, 2, 2);
  p.eps_a = 0.05;
  auto scaled = MakeRlsModel(p, 2, 2);
  VectorXd y(2), xi(2), x = VectorXd::Zero(2);
  y << 0.3, -0.5;
  xi << 0.02, -0.01;
  plain->Learn(x, y, x, xi);
  scaled->Learn(x, y, x, xi);
  auto get = [](ForwardModel& m, const char* name) -> MatrixXd {
    for (const auto& nm : m.Parameters())
      if (nm.name == name) return *nm.value;
    return {};
  };
  const MatrixXd a0 = MatrixXd::Identity(2, 2);
  EXPECT_TRUE((get(*scaled, "model/A") - a0).isApprox(0.05 * (get(*plain, "model/A") - a0), 1e-12));
  EXPECT_TRUE(get(*scaled, "model/b").isApprox(0.05 * get(*plain, "model/b"), 1e-12));
  EXPECT_EQ(get(*scaled, "model/P"), get(*plain, "model/P"));
}

TEST(ThesisModels, EsnReadoutCanStartAsXPlusY) {
  EsnModelParams p;
  p.units = 10;
  p.xo_init = 1.0;
  p.a_init = 1.0;
  Rng rng(3);
  auto esn = MakeEsnModel(p, 2, 2, rng);
  VectorXd x(2), y(2), xhat(2);
  x << 0.2, -0.4;
  y << 0.1, 0.3;
  esn->Map(x, y, xhat);
  EXPECT_TRUE(xhat.isApprox(x + y, 1e-15)) << xhat.transpose();
}

}  // namespace
}  // namespace homeo::learners
