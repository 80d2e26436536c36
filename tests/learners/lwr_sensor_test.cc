// LWR in the thesis author's Ch. 4 program's form (model.kind = "lwr" with kernel = "sensor"; thesis
// Sec 4.2.1.2, eq 4.2; docs/equations.md "LWR model"): known answers for the kernel on the unsquared
// sensor-space distance, the weighted no-intercept fit, its Jacobians, the two sample pairings, the
// ring buffer and the prior before (or away from) any data.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"

using namespace homeo;
using namespace homeo::learners;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

LwrModelParams SensorParams() {
  LwrModelParams p;
  p.kernel = "sensor";
  return p;
}

// Stores the forward pair (y, x) through the interface: Learn(x_prev, y_prev, x, ξ) keeps (x, y_prev).
void Store(ForwardModel& model, const VectorXd& x, const VectorXd& y) {
  const VectorXd unused = VectorXd::Constant(x.size(), 99.0);
  model.Learn(unused, y, x, VectorXd::Zero(x.size()));
}

const MatrixXd& ModelA(const ForwardModel& model) {
  for (const auto& nm : model.Parameters())
    if (nm.name == "model/A") return *nm.value;
  throw std::runtime_error("no model/A");
}

VectorXd V2(double a, double b) { return (VectorXd(2) << a, b).finished(); }
VectorXd V1(double a) { return VectorXd::Constant(1, a); }

}  // namespace

// (1) The weights: on a hand-made buffer of 3 samples (n = 2, m = 1) the fit is A = Σ w y x / Σ w y² with
// w_k = exp(−‖x_q − x_k‖/(2σ²)), the Euclidean distance not squared, σ² = sigma_sq. The reference values
// with the squared distance or with σ in place of σ² differ by far more than the tolerance.
TEST(LwrSensor, WeightsUseTheUnsquaredSensorDistanceOverTwoSigmaSquared) {
  for (const double sigma_sq : {0.2, 0.7}) {
    SCOPED_TRACE(sigma_sq);
    LwrModelParams p = SensorParams();
    p.sigma_sq = sigma_sq;
    auto model = MakeLwrModel(p, 2, 1);
    const std::vector<VectorXd> xs = {V2(0.0, 0.0), V2(0.3, -0.4), V2(-1.0, 0.6)};
    const std::vector<double> ys = {0.5, -0.8, 1.2};
    for (std::size_t k = 0; k < xs.size(); ++k) Store(*model, xs[k], V1(ys[k]));
    const VectorXd xq = V2(0.1, 0.2);
    auto expected = [&](auto weight) {
      VectorXd num = VectorXd::Zero(2);
      double den = 0;
      for (std::size_t k = 0; k < xs.size(); ++k) {
        const double w = weight((xq - xs[k]).norm());
        num += w * ys[k] * xs[k];
        den += w * ys[k] * ys[k];
      }
      return VectorXd(num / den);
    };
    const VectorXd a = expected([&](double d) { return std::exp(-d / (2 * sigma_sq)); });
    const VectorXd a_squared = expected([&](double d) { return std::exp(-d * d / (2 * sigma_sq)); });
    const VectorXd a_sigma = expected([&](double d) { return std::exp(-d / (2 * std::sqrt(sigma_sq))); });
    ASSERT_GT((a - a_squared).norm(), 1e-3);
    ASSERT_GT((a - a_sigma).norm(), 1e-3);
    VectorXd xhat(2);
    model->Predict(xq, V1(0.6), xhat);
    EXPECT_LT((model->My().col(0) - a).norm(), 1e-12) << model->My().transpose() << " vs " << a.transpose();
    EXPECT_LT((xhat - 0.6 * a).norm(), 1e-12);
  }
}

// (2) A plant whose slope differs in two sensor regions: x = A1·y around p1 = (1.5, 1.5) and x = A2·y around
// p2 = (−1.5, −1.5) (samples interleaved, small noise). The fit at a query near p1 recovers A1 and near p2
// recovers A2; one global least-squares fit over the same samples is far from both.
TEST(LwrSensor, RecoversTheLocalSlopeOfEachSensorRegion) {
  MatrixXd A1(2, 2), A2(2, 2);
  A1 << 1.0, 0.3, -0.2, 0.8;
  A2 << -0.7, 0.1, 0.4, -1.1;
  const VectorXd p1 = V2(1.5, 1.5), p2 = V2(-1.5, -1.5);
  auto model = MakeLwrModel(SensorParams(), 2, 2);
  Rng rng(12);
  MatrixXd G = MatrixXd::Zero(2, 2), R = MatrixXd::Zero(2, 2);  // global fit, unweighted
  for (int t = 0; t < 1000; ++t) {
    const bool first = t % 2 == 0;
    const MatrixXd& A = first ? A1 : A2;
    const VectorXd x0 = (first ? p1 : p2) + V2(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3));
    const VectorXd y = A.inverse() * x0;
    const VectorXd x = A * y + V2(0.002 * rng.Normal(), 0.002 * rng.Normal());
    Store(*model, x, y);
    G += y * y.transpose();
    R += y * x.transpose();
  }
  const MatrixXd global = (G.inverse() * R).transpose();
  VectorXd xhat(2);
  const VectorXd y = V2(0.4, -0.3);
  model->Predict(p1 + V2(0.05, -0.05), y, xhat);
  const double e1 = (model->My() - A1).cwiseAbs().maxCoeff();
  EXPECT_LT((xhat - model->My() * y).norm(), 1e-12);
  model->Predict(p2 + V2(-0.05, 0.05), y, xhat);
  const double e2 = (model->My() - A2).cwiseAbs().maxCoeff();
  std::cout << "[lwr-sensor] max |A − A_r|: region 1 " << e1 << ", region 2 " << e2 << "; global fit vs A1 "
            << (global - A1).cwiseAbs().maxCoeff() << "\n";
  EXPECT_LT(e1, 0.02);
  EXPECT_LT(e2, 0.02);
  EXPECT_GT((global - A1).cwiseAbs().maxCoeff(), 0.3);
  EXPECT_GT((global - A2).cwiseAbs().maxCoeff(), 0.3);
}

// (3) M_y is the fitted A (the weights do not depend on y: no curvature); M_x is null by default and
// s_fixed·I with s_fixed ≠ 0, while the prediction stays x̂ = A y (no S x), as in the program.
TEST(LwrSensor, MyIsTheFitAndMxIsTheFixedSOrNull) {
  Rng rng(3);
  for (const double s : {0.0, 0.05, -0.3}) {
    SCOPED_TRACE(s);
    LwrModelParams p = SensorParams();
    p.window = 50;
    p.s_fixed = s;
    auto model = MakeLwrModel(p, 3, 2);
    auto plain = MakeLwrModel(SensorParams(), 3, 2);
    for (int t = 0; t < 80; ++t) {
      VectorXd x(3), y(2);
      for (int i = 0; i < 3; ++i) x[i] = rng.Uniform(-1, 1);
      for (int i = 0; i < 2; ++i) y[i] = rng.Uniform(-1, 1);
      Store(*model, x, y);
      if (t >= 30) Store(*plain, x, y);  // the same last 50 samples
    }
    EXPECT_FALSE(model->Curved());
    const VectorXd xq = (VectorXd(3) << 0.2, -0.1, 0.4).finished(), y = V2(0.3, -0.6);
    VectorXd xhat(3), xhat_plain(3), xmap(3);
    model->Predict(xq, y, xhat);
    plain->Predict(xq, y, xhat_plain);
    EXPECT_EQ(&model->My(), &ModelA(*model));
    EXPECT_LT((xhat - model->My() * y).norm(), 1e-14);
    EXPECT_LT((xhat - xhat_plain).norm(), 1e-12);  // s_fixed does not enter the prediction
    EXPECT_GT((model->My() - MatrixXd::Identity(3, 2)).norm(), 0.1);
    model->Map(xq, y, xmap);
    EXPECT_LT((xmap - xhat).norm(), 1e-12);
    if (s == 0.0) {
      EXPECT_EQ(model->Mx(), nullptr);
    } else {
      ASSERT_NE(model->Mx(), nullptr);
      EXPECT_EQ(*model->Mx(), MatrixXd(s * MatrixXd::Identity(3, 3)));
    }
    // M_y at another query is refitted there: Linearise(x, y) depends on x only.
    const MatrixXd at_q = model->My();
    model->Linearise(VectorXd::Constant(3, -0.7), y);
    EXPECT_GT((model->My() - at_q).norm(), 1e-6);
    const MatrixXd at_other = model->My();
    model->Linearise(VectorXd::Constant(3, -0.7), V2(-0.9, 0.9));
    EXPECT_EQ(model->My(), at_other);
  }
}

// (4) The pairing, end to end inside the homeokinetic controller (C fixed at c_init, no bias learning):
// after two steps the buffer holds one sample, so A = x_k / y_k for n = m = 1. Forward pairs store y_0 =
// tanh(c x_0) with the x_1 that followed; same_step_pairs stores it with x_0, the sensors it came from.
TEST(LwrSensor, SameStepPairsStoreTheMotorWithTheSensorsItWasComputedFrom) {
  for (const bool same_step : {false, true}) {
    SCOPED_TRACE(same_step);
    HomeokineticParams hp;
    hp.n = hp.m = 1;
    hp.eps_c = 0.0;
    hp.c_init = 0.9;
    LwrModelParams p = SensorParams();
    p.same_step_pairs = same_step;
    HomeokineticController c(hp, MakeLwrModel(p, 1, 1));
    const double x0 = 0.5, x1 = -0.3, y0 = std::tanh(0.9 * x0);
    VectorXd y(1);
    c.Step(V1(x0), y);
    ASSERT_NEAR(y[0], y0, 1e-15);
    c.Step(V1(x1), y);
    const MatrixXd* a = nullptr;
    for (const auto& nm : c.Parameters())
      if (nm.name == "model/A") a = nm.value;
    ASSERT_NE(a, nullptr);
    EXPECT_NEAR((*a)(0, 0), (same_step ? x0 : x1) / y0, 1e-12);
  }
}

// (4b) The same at the model's interface: Learn(x_prev, y_prev, x) stores (x, y_prev) by default and
// (x_prev, y_prev) with same_step_pairs.
TEST(LwrSensor, LearnStoresTheForwardPairOrTheSameStepPair) {
  for (const bool same_step : {false, true}) {
    LwrModelParams p = SensorParams();
    p.same_step_pairs = same_step;
    auto model = MakeLwrModel(p, 1, 1);
    model->Learn(V1(0.5), V1(2.0), V1(-0.4), V1(0.0));
    model->Linearise(V1(0.0), V1(0.0));
    EXPECT_DOUBLE_EQ(model->My()(0, 0), same_step ? 0.25 : -0.2);
  }
}

// (5) The prior: with an empty buffer the model predicts x̂ = a_init·I y (n×m, also non-square), as it
// does at a query so far from every sample that all weights underflow to 0; with one sample in m = 2 the
// sampled motor direction is fitted and the other keeps the prior slope.
TEST(LwrSensor, PredictsThePriorWhereItHasNoData) {
  for (const auto& [n, m] : std::vector<std::pair<int, int>>{{1, 1}, {3, 2}, {2, 3}}) {
    SCOPED_TRACE(std::to_string(n) + "x" + std::to_string(m));
    LwrModelParams p = SensorParams();
    p.a_init = 0.7;
    auto model = MakeLwrModel(p, n, m);
    const MatrixXd prior = 0.7 * MatrixXd::Identity(n, m);
    EXPECT_EQ(model->My(), prior);  // before any Predict
    VectorXd y = VectorXd::LinSpaced(m, 0.2, -0.5), xhat(n);
    model->Predict(VectorXd::Constant(n, 0.3), y, xhat);
    EXPECT_LT((model->My() - prior).norm(), 1e-15);
    EXPECT_LT((xhat - prior * y).norm(), 1e-15);
    for (int t = 0; t < 5; ++t) Store(*model, VectorXd::Constant(n, 0.1 * t), VectorXd::Constant(m, 0.5));
    model->Predict(VectorXd::Constant(n, 1000.0), y, xhat);
    EXPECT_LT((model->My() - prior).norm(), 1e-15);
    EXPECT_LT((xhat - prior * y).norm(), 1e-15);
  }
  LwrModelParams p = SensorParams();
  p.a_init = 0.7;
  auto model = MakeLwrModel(p, 2, 2);
  Store(*model, V2(0.3, -0.4), V2(1.0, 0.0));
  VectorXd xhat(2);
  model->Predict(V2(0.2, 0.2), V2(0.5, 0.5), xhat);
  MatrixXd expected(2, 2);
  expected << 0.3, 0.0, -0.4, 0.7;
  EXPECT_LT((model->My() - expected).norm(), 1e-12) << model->My();
}

// (6) The ring buffer keeps the last `window` samples: with window 2, after storing a, b, c the fit is
// the one on b and c alone.
TEST(LwrSensor, KeepsOnlyTheLastWindowSamples) {
  LwrModelParams p = SensorParams();
  p.window = 2;
  auto ring = MakeLwrModel(p, 1, 1), fresh = MakeLwrModel(p, 1, 1);
  Store(*ring, V1(5.0), V1(0.1));  // dropped
  Store(*ring, V1(0.2), V1(0.4));
  Store(*ring, V1(-0.1), V1(0.3));
  Store(*fresh, V1(0.2), V1(0.4));
  Store(*fresh, V1(-0.1), V1(0.3));
  VectorXd a(1), b(1);
  ring->Predict(V1(0.0), V1(1.0), a);
  fresh->Predict(V1(0.0), V1(1.0), b);
  EXPECT_EQ(a, b);
  const double w1 = std::exp(-0.2 / 0.4), w2 = std::exp(-0.1 / 0.4);
  EXPECT_NEAR(a[0], (w1 * 0.4 * 0.2 + w2 * 0.3 * -0.1) / (w1 * 0.16 + w2 * 0.09), 1e-12);
}

// The form is chosen by name; anything else is refused.
TEST(LwrSensor, UnknownKernelIsRefused) {
  LwrModelParams p;
  p.kernel = "gaussian";
  EXPECT_THROW(MakeLwrModel(p, 1, 1), std::invalid_argument);
  p.kernel = "sensor";
  p.sigma_sq = 0.0;
  EXPECT_THROW(MakeLwrModel(p, 1, 1), std::invalid_argument);
}
