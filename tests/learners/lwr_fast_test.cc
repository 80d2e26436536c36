// The one-pass LWR model (model.kind = "lwr", kernel = "motor"; docs/equations.md "LWR model"; its
// compile-time-size sweeps for n, m ≤ 4 and its runtime-size ones) against
// its previous implementation, kept as MakeLwrReferenceModel: the same fit θ = [A b]ᵀ, prediction and
// M_y to round-off (1e-10 relative), and the analytic curvature τ against the reference's central
// differences of M_y (1e-6 relative: the reference's step is 1e-4·σ, so its truncation error is
// ~1e-8 relative). Windows partly filled, full and wrapped around; queries inside and outside the
// samples; the curvature also after a Learn or a Map since the last Linearise; and a short closed
// loop of the homeokinetic controller with either model (C to 1e-8; h, A, b to 1e-6, see there).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"

using namespace homeo;
using namespace homeo::learners;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

VectorXd RandomV(Rng& rng, int n, double lo, double hi) {
  VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = rng.Uniform(lo, hi);
  return v;
}

MatrixXd RandomM(Rng& rng, int r, int c, double lo, double hi) {
  MatrixXd a(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) a(i, j) = rng.Uniform(lo, hi);
  return a;
}

// ‖a − ref‖ / ‖ref‖ (Frobenius), or ‖a − ref‖ when ref is 0.
double RelErr(const MatrixXd& a, const MatrixXd& ref) {
  const double r = ref.norm();
  return r > 0.0 ? (a - ref).norm() / r : (a - ref).norm();
}

const MatrixXd& Param(const ForwardModel& model, const std::string& name) {
  for (const NamedMatrix& nm : model.Parameters())
    if (nm.name == name) return *nm.value;
  throw std::runtime_error("no parameter " + name);
}

// A smooth nonlinear map plus noise, so that the local fits differ from sample to sample.
VectorXd Plant(const MatrixXd& W, const VectorXd& y, Rng& rng) {
  VectorXd x = (W * y).array().tanh().matrix();
  for (int j = 0; j < x.size(); ++j) x[j] += 0.3 * std::sin(3.0 * y[j % y.size()]) + rng.Uniform(-0.05, 0.05);
  return x;
}

// Feeds `samples` random transitions to both models (the same ones).
void FeedBoth(ForwardModel& fast, ForwardModel& ref, Rng& rng, const MatrixXd& W, int samples) {
  const int n = fast.n(), m = fast.m();
  const VectorXd unused = VectorXd::Zero(n);
  for (int t = 0; t < samples; ++t) {
    const VectorXd y = RandomV(rng, m, -0.8, 0.8);
    const VectorXd x = Plant(W, y, rng);
    fast.Learn(unused, y, x, unused);
    ref.Learn(unused, y, x, unused);
  }
}

constexpr double kFitTol = 1e-10;  // A, b, x̂, M_y: the same arithmetic, summed in another order
constexpr double kCurvTol = 1e-6;  // τ: analytic against the reference's central differences

struct Case {
  int n, m;
  int window;
  int samples;  // < window: partly filled; = window: full; > window: wrapped around
  double sigma;
};

// The largest relative errors seen, printed at the end of the comparison test.
double max_fit_err = 0.0, max_curv_err = 0.0;

double Track(double err, double& max_err) {
  max_err = std::max(max_err, err);
  return err;
}

// Linearises both models at y and compares M_y, A, b; then Curvature for random χ, u.
void CompareAt(ForwardModel& fast, ForwardModel& ref, const VectorXd& y, Rng& rng) {
  const int n = fast.n(), m = fast.m();
  const VectorXd x = VectorXd::Zero(n);
  VectorXd xf(n), xr(n);
  fast.Predict(x, y, xf);
  ref.Predict(x, y, xr);
  EXPECT_LT(Track(RelErr(xf, xr), max_fit_err), kFitTol) << "x̂ fast " << xf.transpose() << "\nref " << xr.transpose();
  EXPECT_LT(Track(RelErr(fast.My(), ref.My()), max_fit_err), kFitTol) << "My fast\n"
                                                                      << fast.My() << "\nref\n"
                                                                      << ref.My();
  EXPECT_LT(Track(RelErr(Param(fast, "model/A"), Param(ref, "model/A")), max_fit_err), kFitTol);
  EXPECT_LT(Track(RelErr(Param(fast, "model/b"), Param(ref, "model/b")), max_fit_err), kFitTol);
  // Map (const) gives the same prediction and leaves the linearisation alone
  VectorXd xm(n);
  fast.Map(x, y, xm);
  EXPECT_LT(RelErr(xm, xr), kFitTol);
  fast.Map(x, RandomV(rng, m, -1, 1), xm);
  for (int rep = 0; rep < 3; ++rep) {
    const VectorXd chi = RandomV(rng, n, -1, 1), eta = RandomV(rng, n, -1, 1), u = RandomV(rng, m, -1, 1);
    VectorXd tf = VectorXd::Constant(m, 7.0), tr = VectorXd::Constant(m, -7.0);
    fast.Curvature(chi, eta, u, tf);
    ref.Curvature(chi, eta, u, tr);
    EXPECT_LT(Track(RelErr(tf, tr), max_curv_err), kCurvTol)
        << "tau fast " << tf.transpose() << "\nref " << tr.transpose();
  }
}

}  // namespace

TEST(LwrFast, FitPredictionJacobianAndCurvatureMatchTheReference) {
  const std::vector<Case> cases = {
      {1, 1, 2000, 300, 0.5}, {1, 1, 40, 40, 0.5},    {1, 1, 40, 137, 0.2},    {2, 2, 2000, 700, 0.5},
      {2, 2, 60, 211, 0.5},   {2, 2, 300, 300, 1.5},  {4, 4, 2000, 2000, 0.5}, {4, 4, 150, 404, 0.5},
      {3, 5, 2000, 900, 0.5}, {3, 5, 90, 333, 0.8},   {5, 3, 120, 50, 0.5},    {12, 12, 500, 777, 0.5},
      {2, 3, 100, 260, 0.5},  {4, 1, 2000, 150, 0.5}, {6, 2, 70, 70, 0.5},
  };
  Rng rng(20240611);
  for (const Case& k : cases) {
    SCOPED_TRACE(std::to_string(k.n) + "x" + std::to_string(k.m) + " window " + std::to_string(k.window) + " samples " +
                 std::to_string(k.samples) + " sigma " + std::to_string(k.sigma));
    LwrModelParams p;
    p.window = k.window;
    p.sigma = k.sigma;
    auto fast = MakeLwrModel(p, k.n, k.m);
    auto ref = MakeLwrReferenceModel(p, k.n, k.m);
    const MatrixXd W = MatrixXd::Identity(k.n, k.m) + RandomM(rng, k.n, k.m, -0.4, 0.4);
    FeedBoth(*fast, *ref, rng, W, k.samples);
    for (int query = 0; query < 4; ++query) {
      // inside the samples, and (last) partly outside them
      const VectorXd y = RandomV(rng, k.m, query < 3 ? -0.8 : -1.0, query < 3 ? 0.8 : 1.0);
      CompareAt(*fast, *ref, y, rng);
    }
  }
  std::cout << "[lwr-fast] largest relative error against the reference: x̂, M_y, A, b " << max_fit_err
            << "; curvature τ " << max_curv_err << "\n";
}

// The curvature refers to the window as it is when Curvature is called, at the last linearisation
// point: after a Learn (the controller's order is Curvature, Learn, Predict, but the interface allows
// any) and after a second Linearise elsewhere, the fast model refits as the reference does.
TEST(LwrFast, CurvatureAfterLearnOrAtANewPointRefitsLikeTheReference) {
  Rng rng(5);
  LwrModelParams p;
  p.window = 80;
  for (int m : {1, 3}) {
    const int n = m + 1;
    auto fast = MakeLwrModel(p, n, m);
    auto ref = MakeLwrReferenceModel(p, n, m);
    const MatrixXd W = MatrixXd::Identity(n, m);
    FeedBoth(*fast, *ref, rng, W, 120);
    const VectorXd x = VectorXd::Zero(n);
    VectorXd xf(n), xr(n);
    const VectorXd y1 = RandomV(rng, m, -0.5, 0.5), y2 = RandomV(rng, m, -0.5, 0.5);
    fast->Linearise(x, y1);
    ref->Linearise(x, y1);
    FeedBoth(*fast, *ref, rng, W, 3);  // overwrites three slots of the ring buffer
    const VectorXd chi = RandomV(rng, n, -1, 1), eta = RandomV(rng, n, -1, 1), u = RandomV(rng, m, -1, 1);
    VectorXd tf(m), tr(m);
    fast->Curvature(chi, eta, u, tf);
    ref->Curvature(chi, eta, u, tr);
    EXPECT_LT(RelErr(tf, tr), kCurvTol) << "after Learn: fast " << tf.transpose() << " ref " << tr.transpose();
    // M_y still refers to the fit before the Learn, for both
    EXPECT_LT(RelErr(fast->My(), ref->My()), kFitTol);
    fast->Linearise(x, y2);
    ref->Linearise(x, y2);
    fast->Curvature(chi, eta, u, tf);
    ref->Curvature(chi, eta, u, tr);
    EXPECT_LT(RelErr(tf, tr), kCurvTol) << "at y2: fast " << tf.transpose() << " ref " << tr.transpose();
    // and the sizes: τ is resized if it comes in wrong
    VectorXd t0;
    fast->Curvature(chi, eta, u, t0);
    EXPECT_EQ(t0.size(), m);
  }
}

// Before any data the model is its prior: x̂ = a_init·y, M_y = a_init·I, no curvature.
TEST(LwrFast, EmptyWindowIsThePrior) {
  LwrModelParams p;
  p.a_init = 0.7;
  auto fast = MakeLwrModel(p, 3, 2);
  const VectorXd x = VectorXd::Zero(3);
  VectorXd y(2), xhat(3), tau(2);
  y << 0.3, -0.4;
  fast->Predict(x, y, xhat);
  const MatrixXd A0 = 0.7 * MatrixXd::Identity(3, 2);
  EXPECT_LT((xhat - A0 * y).norm(), 1e-12);
  EXPECT_LT((fast->My() - A0).norm(), 1e-12);
  fast->Curvature(VectorXd::Ones(3), VectorXd::Ones(3), VectorXd::Ones(2), tau);
  EXPECT_EQ(tau.norm(), 0.0);
  EXPECT_THROW(
      [] {
        LwrModelParams s;
        s.kernel = "sensor";
        MakeLwrReferenceModel(s, 2, 2);
      }(),
      std::invalid_argument);
}

// The homeokinetic controller with either model, from the same sensor inputs and the same start: the
// curvature enters ΔC and Δh, the model's M_y enters L. C (near I) agrees to 1e-8 relative. h, A and b
// to 1e-6: Δh = ε_C(… + G'τ) carries the reference's finite-difference error of τ (~1e-8 relative
// per step, more where τ is small) straight into h, and through the motor commands into the samples
// the models learn from; between the two models that, not round-off, is the difference in h, A, b.
TEST(LwrFast, ClosedLoopControllerMatchesTheReference) {
  constexpr double kLoopTol = 1e-6;
  for (int dim : {1, 2, 4}) {
    SCOPED_TRACE("n = m = " + std::to_string(dim));
    HomeokineticParams hp;
    hp.n = dim;
    hp.m = dim;
    LwrModelParams lp;
    lp.window = 50;  // wraps around within the run
    HomeokineticController fast(hp, MakeLwrModel(lp, dim, dim));
    HomeokineticController ref(hp, MakeLwrReferenceModel(lp, dim, dim));
    Rng rng(31 + dim);
    const MatrixXd W = 1.2 * MatrixXd::Identity(dim, dim) + RandomM(rng, dim, dim, -0.2, 0.2);
    VectorXd x = RandomV(rng, dim, -0.1, 0.1);
    VectorXd yf(dim), yr(dim);
    double max_c = 0.0, err_c = 0.0, err_h = 0.0, err_a = 0.0, err_b = 0.0, err_tau = 0.0;
    for (int t = 0; t < 80; ++t) {
      fast.Step(x, yf);
      ref.Step(x, yr);  // the same input: the reference's own loop would only add its round-off
      err_c = std::max(err_c, RelErr(fast.C(), ref.C()));
      err_h = std::max(err_h, RelErr(fast.h(), ref.h()));
      err_a = std::max(err_a, RelErr(fast.A(), ref.A()));
      err_b = std::max(err_b, RelErr(fast.b(), ref.b()));
      err_tau = std::max(err_tau, RelErr(fast.signals().tau, ref.signals().tau));
      ASSERT_LT(RelErr(fast.C(), ref.C()), 1e-8) << "step " << t << "\nfast\n" << fast.C() << "\nref\n" << ref.C();
      ASSERT_LT(RelErr(fast.h(), ref.h()), kLoopTol) << "step " << t;
      ASSERT_LT(RelErr(fast.A(), ref.A()), kLoopTol) << "step " << t;
      ASSERT_LT(RelErr(fast.b(), ref.b()), kLoopTol) << "step " << t;
      max_c = std::max(max_c, (fast.C() - MatrixXd::Identity(dim, dim)).cwiseAbs().maxCoeff());
      x = (W * yf).array().tanh().matrix() + RandomV(rng, dim, -0.05, 0.05);
    }
    std::cout
        << "[lwr-fast] closed loop " << dim << "x" << dim << ": largest relative difference C " << err_c << ", h "
        << err_h << ", A " << err_a << ", b " << err_b << "; tau " << err_tau
        << " (not checked here: where τ passes near 0 the reference's finite differences are relatively coarser)\n";
    EXPECT_GT(max_c, 1e-3);  // the controller did learn: C moved away from its start
    EXPECT_TRUE(fast.Finite());
  }
}
