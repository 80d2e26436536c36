// Tests of the homeokinetic controller (thesis Sec 3.2.3-3.2.4, corrections per docs/equations.md).

#include "homeo/learners/homeokinetic.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "homeo/core/rng.h"

// ---------------------------------------------------------------------------------------------
// Heap-allocation counter for the allocation-free Step test. On glibc the executable's malloc,
// calloc and realloc interpose libc's and forward to __libc_*; counting is off except inside
// the measured region, so the rest of the test binary is unaffected. Eigen allocates through
// std::malloc / std::realloc, and libstdc++'s operator new through malloc.
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__) && \
    !defined(HOMEO_NO_MALLOC_HOOK)
#define HOMEO_HAVE_MALLOC_HOOK 1
namespace {
std::atomic<bool> g_count_allocs{false};
std::atomic<long> g_alloc_count{0};
void NoteAlloc() {
  if (g_count_allocs.load(std::memory_order_relaxed)) {
    g_alloc_count.fetch_add(1, std::memory_order_relaxed);
  }
}
}  // namespace
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* malloc(std::size_t size) noexcept {
  NoteAlloc();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  NoteAlloc();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  NoteAlloc();
  return __libc_realloc(ptr, size);
}
}  // extern "C"
#endif

namespace homeo::learners {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Shape {
  int m;  // motors
  int n;  // sensors
};

std::string ShapeName(const Shape& s, bool extended) {
  std::ostringstream os;
  os << s.m << "x" << s.n << (extended ? " extended" : "");
  return os.str();
}

const std::vector<Shape> kShapes = {{1, 1}, {2, 1}, {4, 4}, {12, 12}};

MatrixXd RandomMatrix(Rng& rng, int rows, int cols, double lo, double hi) {
  MatrixXd r(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i) r(i, j) = rng.Uniform(lo, hi);
  }
  return r;
}

VectorXd RandomVector(Rng& rng, int size, double lo, double hi) { return RandomMatrix(rng, size, 1, lo, hi).col(0); }

double RelErr(const MatrixXd& analytic, const MatrixXd& reference) {
  return (analytic - reference).norm() / reference.norm();
}

// Reference time-loop error E = ‖L⁻¹ξ‖², L = A G'(Cx + h) C (+S), by a full-pivot LU solve
// (independent of the implementation's regularised LDLT route).
double TimeLoopError(const MatrixXd& C, const VectorXd& h, const MatrixXd& A, const MatrixXd* S, const VectorXd& x,
                     const VectorXd& xi) {
  const VectorXd y = (C * x + h).array().tanh().matrix();
  const VectorXd gp = (1.0 - y.array().square()).matrix();
  MatrixXd L = A * gp.asDiagonal() * C;
  if (S != nullptr) L += *S;
  const VectorXd eta = L.fullPivLu().solve(xi);
  return eta.squaredNorm();
}

// Central finite-difference gradient of E w.r.t. C and h.
void TimeLoopErrorFdGradient(const MatrixXd& C, const VectorXd& h, const MatrixXd& A, const MatrixXd* S,
                             const VectorXd& x, const VectorXd& xi, double step, MatrixXd& gC, VectorXd& gh) {
  gC.resize(C.rows(), C.cols());
  gh.resize(h.size());
  for (Eigen::Index j = 0; j < C.cols(); ++j) {
    for (Eigen::Index i = 0; i < C.rows(); ++i) {
      MatrixXd cp = C, cm = C;
      cp(i, j) += step;
      cm(i, j) -= step;
      gC(i, j) = (TimeLoopError(cp, h, A, S, x, xi) - TimeLoopError(cm, h, A, S, x, xi)) / (2.0 * step);
    }
  }
  for (Eigen::Index i = 0; i < h.size(); ++i) {
    VectorXd hp = h, hm = h;
    hp(i) += step;
    hm(i) -= step;
    gh(i) = (TimeLoopError(C, hp, A, S, x, xi) - TimeLoopError(C, hm, A, S, x, xi)) / (2.0 * step);
  }
}

// Prediction error P = ‖x − (A y + b + S x_prev)‖².
double PredError(const MatrixXd& A, const VectorXd& b, const MatrixXd* S, const VectorXd& x, const VectorXd& y_prev,
                 const VectorXd& x_prev) {
  VectorXd xhat = A * y_prev + b;
  if (S != nullptr) xhat += *S * x_prev;
  return (x - xhat).squaredNorm();
}

// A synthetic world x_{t+1} = W y_t + noise with W near the identity, keeps ξ small and L sane.
struct World {
  MatrixXd W;
  double noise;
  VectorXd Next(const VectorXd& y, Rng& rng) const {
    return W * y + RandomVector(rng, static_cast<int>(W.rows()), -noise, noise);
  }
};

World MakeWorld(const Shape& s, Rng& rng) {
  return World{MatrixXd::Identity(s.n, s.m) + RandomMatrix(rng, s.n, s.m, -0.1, 0.1), 0.05};
}

// -------------------------------------------------------------------------------------------
// 1. Controller rule = −½ ∂E/∂C, −½ ∂E/∂h (docs/equations.md, eqs 3.27/3.28), finite differences.

TEST(HomeokineticGradient, MatchesFiniteDifferenceOfTimeLoopError) {
  Rng rng(12345);
  double worst = 0.0;
  for (const bool extended : {false, true}) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(ShapeName(s, extended));
      for (int rep = 0; rep < 3; ++rep) {
        const double scale_c = rng.Uniform(0.8, 1.3);
        const double scale_a = rng.Uniform(0.7, 1.2);
        const MatrixXd C = scale_c * MatrixXd::Identity(s.m, s.n) + RandomMatrix(rng, s.m, s.n, -0.1, 0.1);
        const VectorXd h = RandomVector(rng, s.m, -0.1, 0.1);
        const MatrixXd A = scale_a * MatrixXd::Identity(s.n, s.m) + RandomMatrix(rng, s.n, s.m, -0.1, 0.1);
        const MatrixXd S_mat = 0.05 * MatrixXd::Identity(s.n, s.n) + RandomMatrix(rng, s.n, s.n, -0.02, 0.02);
        const MatrixXd* S = extended ? &S_mat : nullptr;
        const VectorXd x = RandomVector(rng, s.n, -0.5, 0.5);
        const VectorXd xi = RandomVector(rng, s.n, -0.1, 0.1);
        const double eps_c = 0.37;

        MatrixXd dC;
        VectorXd dh;
        HomeokineticSignals sig;
        HomeokineticController::ControllerGradient(C, h, A, S, x, xi, eps_c, 0.0, dC, dh, &sig);

        MatrixXd gC;
        VectorXd gh;
        TimeLoopErrorFdGradient(C, h, A, S, x, xi, 1e-6, gC, gh);
        ASSERT_GT(gC.norm(), 0.0);
        ASSERT_GT(gh.norm(), 0.0);
        const double err_c = RelErr(dC / eps_c, -0.5 * gC);
        const double err_h = RelErr(dh / eps_c, -0.5 * gh);
        worst = std::max({worst, err_c, err_h});
        EXPECT_LT(err_c, 1e-6) << "dC/eps\n" << dC / eps_c << "\n-dE/dC/2\n" << -0.5 * gC;
        EXPECT_LT(err_h, 1e-6);
        // The signals describe the same update: E = ηᵀη equals the reference (λ = 0).
        EXPECT_NEAR(sig.tle, TimeLoopError(C, h, A, S, x, xi), 1e-10 * sig.tle);
        EXPECT_EQ(sig.xi, xi);

        // Without the sig pointer the numbers are identical.
        MatrixXd dC2;
        VectorXd dh2;
        HomeokineticController::ControllerGradient(C, h, A, S, x, xi, eps_c, 0.0, dC2, dh2);
        EXPECT_EQ(dC2, dC);
        EXPECT_EQ(dh2, dh);
      }
    }
  }
  std::cout << "[fd] worst relative error of the controller gradient: " << worst << "\n";
  RecordProperty("fd_worst_rel_err", std::to_string(worst));
}

// Drives a controller for `steps` steps in a world; returns the next sensor vector x_t and
// sets x_prev to x_{t−1} (the input of the last Step).
VectorXd Drive(HomeokineticController& ctl, const World& world, Rng& rng, int steps, VectorXd& x_prev) {
  VectorXd x = RandomVector(rng, static_cast<int>(world.W.rows()), -0.5, 0.5);
  VectorXd y;
  for (int t = 0; t < steps; ++t) {
    x_prev = x;
    ctl.Step(x, y);
    x = world.Next(y, rng);
  }
  return x;
}

HomeokineticParams UnclippedParams(const Shape& s, bool extended) {
  HomeokineticParams p;
  p.m = s.m;
  p.n = s.n;
  p.eps_c = 0.05;
  p.eps_a = 0.1;
  p.pinv_lambda = 0.0;
  p.clip_c = 0.0;
  p.clip_a = 0.0;
  p.extended = extended;
  return p;
}

// The update Step applies (no clipping) equals −ε_C/2 ∂E/∂(C, h) at x_{t−1}, with the model of
// before the step (controller first, then model), after the state has left its initial values.
TEST(HomeokineticGradient, StepUpdateMatchesFiniteDifference) {
  Rng rng(777);
  for (const bool extended : {false, true}) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(ShapeName(s, extended));
      const HomeokineticParams p = UnclippedParams(s, extended);
      HomeokineticController ctl(p);
      const World world = MakeWorld(s, rng);
      VectorXd x_prev;
      const VectorXd x = Drive(ctl, world, rng, 20, x_prev);
      const MatrixXd C0 = ctl.C(), A0 = ctl.A(), S0 = ctl.S();
      const VectorXd h0 = ctl.h().col(0);
      const VectorXd xi = x - ctl.Prediction();
      VectorXd y;
      ctl.Step(x, y);
      ASSERT_TRUE(ctl.signals().xi.isApprox(xi, 1e-14));
      EXPECT_DOUBLE_EQ(ctl.PredictionError(), xi.squaredNorm());
      const MatrixXd dC = ctl.C() - C0;
      const VectorXd dh = ctl.h().col(0) - h0;

      MatrixXd gC;
      VectorXd gh;
      TimeLoopErrorFdGradient(C0, h0, A0, extended ? &S0 : nullptr, x_prev, xi, 1e-6, gC, gh);
      EXPECT_LT(RelErr(dC / p.eps_c, -0.5 * gC), 1e-6);
      EXPECT_LT(RelErr(dh / p.eps_c, -0.5 * gh), 1e-6);
    }
  }
}

// Step's internal non-allocating gradient gives the same numbers as the static helper, along a
// whole run with the default regularisation (λ = 1e-6), using the model of before each step.
TEST(HomeokineticGradient, StepAgreesWithStaticHelper) {
  Rng rng(4242);
  for (const bool extended : {false, true}) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(ShapeName(s, extended));
      HomeokineticParams p = UnclippedParams(s, extended);
      p.pinv_lambda = 1e-6;
      HomeokineticController ctl(p);
      const World world = MakeWorld(s, rng);
      VectorXd x = RandomVector(rng, s.n, -0.5, 0.5);
      VectorXd x_prev, y;
      for (int t = 0; t < 60; ++t) {
        const MatrixXd C0 = ctl.C(), A0 = ctl.A(), S0 = ctl.S();
        const VectorXd h0 = ctl.h().col(0);
        const VectorXd xi = x - ctl.Prediction();
        ctl.Step(x, y);
        if (t > 0) {
          MatrixXd dC;
          VectorXd dh;
          HomeokineticSignals sig;
          HomeokineticController::ControllerGradient(C0, h0, A0, extended ? &S0 : nullptr, x_prev, xi, p.eps_c,
                                                     p.pinv_lambda, dC, dh, &sig);
          ASSERT_LT((ctl.C() - C0 - dC).norm(), 1e-13 * (1.0 + dC.norm())) << "t=" << t;
          ASSERT_LT((ctl.h().col(0) - h0 - dh).norm(), 1e-13 * (1.0 + dh.norm())) << "t=" << t;
          const HomeokineticSignals& got = ctl.signals();
          ASSERT_TRUE(got.L.isApprox(sig.L, 1e-14));
          ASSERT_TRUE(got.eta.isApprox(sig.eta, 1e-12));
          ASSERT_TRUE(got.chi.isApprox(sig.chi, 1e-12));
          ASSERT_TRUE(got.mu.isApprox(sig.mu, 1e-12));
          ASSERT_TRUE(got.zeta.isApprox(sig.zeta, 1e-12));
          ASSERT_NEAR(got.tle, sig.tle, 1e-12 * sig.tle);
        }
        x_prev = x;
        x = world.Next(y, rng);
      }
      EXPECT_TRUE(ctl.Finite());
    }
  }
}

// With λ > 0 the rule is the gradient of the regularised error only approximately; η and χ
// must still be L⁺ξ and (Lᵀ)⁺η with L⁺ = Lᵀ(LLᵀ + λI)⁻¹ (checked against an explicit formula).
TEST(HomeokineticGradient, RegularisedPseudoInverse) {
  Rng rng(99);
  const Shape s{4, 4};
  // A nearly singular L: the first two columns of C almost equal.
  MatrixXd C = MatrixXd::Identity(s.m, s.n);
  C.col(1) = C.col(0) + 1e-5 * RandomVector(rng, s.m, -1.0, 1.0);
  const VectorXd h = VectorXd::Zero(s.m);
  const MatrixXd A = MatrixXd::Identity(s.n, s.m);
  const VectorXd x = RandomVector(rng, s.n, -0.3, 0.3);
  const VectorXd xi = RandomVector(rng, s.n, -0.1, 0.1);
  const double lambda = 1e-3;
  MatrixXd dC;
  VectorXd dh;
  HomeokineticSignals sig;
  HomeokineticController::ControllerGradient(C, h, A, nullptr, x, xi, 1.0, lambda, dC, dh, &sig);
  const MatrixXd& L = sig.L;
  const MatrixXd gram_inv = (L * L.transpose() + lambda * MatrixXd::Identity(s.n, s.n)).inverse();
  const VectorXd eta = L.transpose() * gram_inv * xi;
  const VectorXd chi = gram_inv * L * eta;
  EXPECT_LT(RelErr(sig.eta, eta), 1e-9);
  EXPECT_LT(RelErr(sig.chi, chi), 1e-9);
  EXPECT_TRUE(dC.allFinite());
  EXPECT_TRUE(dh.allFinite());
}

// -------------------------------------------------------------------------------------------
// 2. Model update = −ε_A/2 ∂‖ξ‖²/∂(A, b, S) (docs/equations.md, eqs 3.31/3.32), finite differences.

TEST(HomeokineticModel, UpdateMatchesFiniteDifferenceOfPredictionError) {
  Rng rng(2024);
  const double step = 1e-6;
  for (const bool extended : {false, true}) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(ShapeName(s, extended));
      const HomeokineticParams p = UnclippedParams(s, extended);
      HomeokineticController ctl(p);
      const World world = MakeWorld(s, rng);
      VectorXd x_prev;
      // A noisier world so the model has a real error to correct.
      const VectorXd x = Drive(ctl, world, rng, 15, x_prev) + RandomVector(rng, s.n, -0.2, 0.2);
      // y_{t−1} is the last motor output; recompute it from the (unchanged) controller state.
      const VectorXd y_last = (ctl.C() * x_prev + ctl.h().col(0)).array().tanh().matrix();
      const MatrixXd A0 = ctl.A(), S0 = ctl.S();
      const VectorXd b0 = ctl.b().col(0);
      const MatrixXd* S = extended ? &S0 : nullptr;
      ASSERT_NEAR(PredError(A0, b0, S, x, y_last, x_prev), (x - ctl.Prediction()).squaredNorm(), 1e-12);
      VectorXd y;
      ctl.Step(x, y);
      const MatrixXd dA = ctl.A() - A0;
      const VectorXd db = ctl.b().col(0) - b0;
      const MatrixXd dS = ctl.S() - S0;

      MatrixXd gA(A0.rows(), A0.cols());
      for (Eigen::Index j = 0; j < A0.cols(); ++j) {
        for (Eigen::Index i = 0; i < A0.rows(); ++i) {
          MatrixXd ap = A0, am = A0;
          ap(i, j) += step;
          am(i, j) -= step;
          gA(i, j) = (PredError(ap, b0, S, x, y_last, x_prev) - PredError(am, b0, S, x, y_last, x_prev)) / (2.0 * step);
        }
      }
      VectorXd gb(b0.size());
      for (Eigen::Index i = 0; i < b0.size(); ++i) {
        VectorXd bp = b0, bm = b0;
        bp(i) += step;
        bm(i) -= step;
        gb(i) = (PredError(A0, bp, S, x, y_last, x_prev) - PredError(A0, bm, S, x, y_last, x_prev)) / (2.0 * step);
      }
      EXPECT_LT(RelErr(dA, -0.5 * p.eps_a * gA), 1e-6);
      EXPECT_LT(RelErr(db, -0.5 * p.eps_a * gb), 1e-6);
      if (extended) {
        MatrixXd gS(S0.rows(), S0.cols());
        for (Eigen::Index j = 0; j < S0.cols(); ++j) {
          for (Eigen::Index i = 0; i < S0.rows(); ++i) {
            MatrixXd sp = S0, sm = S0;
            sp(i, j) += step;
            sm(i, j) -= step;
            gS(i, j) =
                (PredError(A0, b0, &sp, x, y_last, x_prev) - PredError(A0, b0, &sm, x, y_last, x_prev)) / (2.0 * step);
          }
        }
        EXPECT_LT(RelErr(dS, -0.5 * p.eps_a * gS), 1e-6);
      } else {
        EXPECT_EQ(ctl.S(), MatrixXd::Zero(s.n, s.n));
      }
    }
  }
}

TEST(HomeokineticModel, FrozenWhenRatesAreZero) {
  HomeokineticParams p;
  p.m = 2;
  p.n = 3;
  p.eps_c = 0.0;
  p.eps_a = 0.0;
  p.extended = true;
  HomeokineticController ctl(p);
  const HomeokineticController fresh(p);
  Rng rng(5);
  VectorXd y;
  for (int t = 0; t < 10; ++t) ctl.Step(RandomVector(rng, 3, -1.0, 1.0), y);
  EXPECT_EQ(ctl.C(), fresh.C());
  EXPECT_EQ(ctl.h(), fresh.h());
  EXPECT_EQ(ctl.A(), fresh.A());
  EXPECT_EQ(ctl.b(), fresh.b());
  EXPECT_EQ(ctl.S(), fresh.S());
  EXPECT_GT(ctl.signals().tle, 0.0);  // signals are still computed
}

// -------------------------------------------------------------------------------------------
// 3. Clipping and the logarithmic error (docs/equations.md regularisation).

TEST(HomeokineticRegularisation, HugeRatesAreClippedPerElement) {
  Rng rng(31);
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(ShapeName(s, true));
    HomeokineticParams p;
    p.m = s.m;
    p.n = s.n;
    p.eps_c = 1e6;
    p.eps_a = 1e6;
    p.extended = true;
    HomeokineticController ctl(p);
    VectorXd y;
    bool c_hit = false, a_hit = false;
    for (int t = 0; t < 30; ++t) {
      const MatrixXd C0 = ctl.C(), h0 = ctl.h(), A0 = ctl.A(), b0 = ctl.b(), S0 = ctl.S();
      ctl.Step(RandomVector(rng, s.n, -0.8, 0.8), y);
      const double dc = (ctl.C() - C0).cwiseAbs().maxCoeff();
      const double dh = (ctl.h() - h0).cwiseAbs().maxCoeff();
      const double da = std::max({(ctl.A() - A0).cwiseAbs().maxCoeff(), (ctl.b() - b0).cwiseAbs().maxCoeff(),
                                  (ctl.S() - S0).cwiseAbs().maxCoeff()});
      ASSERT_LE(dc, p.clip_c * (1.0 + 1e-12)) << "t=" << t;
      ASSERT_LE(dh, p.clip_c * (1.0 + 1e-12)) << "t=" << t;
      ASSERT_LE(da, p.clip_a * (1.0 + 1e-12)) << "t=" << t;
      c_hit = c_hit || dc > 0.99 * p.clip_c;
      a_hit = a_hit || da > 0.99 * p.clip_a;
    }
    EXPECT_TRUE(c_hit) << "controller clipping never became active";
    EXPECT_TRUE(a_hit) << "model clipping never became active";
    EXPECT_TRUE(ctl.Finite());
  }
}

TEST(HomeokineticRegularisation, ClipZeroMeansNoClipping) {
  HomeokineticParams p;
  p.eps_c = 1e3;
  p.clip_c = 0.0;
  p.eps_a = 0.0;
  HomeokineticController ctl(p);
  VectorXd y;
  ctl.Step(VectorXd::Constant(1, 0.3), y);
  const MatrixXd C0 = ctl.C();
  ctl.Step(VectorXd::Constant(1, -0.4), y);
  EXPECT_GT((ctl.C() - C0).cwiseAbs().maxCoeff(), 1.0);
}

TEST(HomeokineticRegularisation, LogErrorScalesControllerUpdate) {
  Rng rng(8);
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(ShapeName(s, false));
    HomeokineticParams p;
    p.m = s.m;
    p.n = s.n;
    p.clip_c = 0.0;
    HomeokineticParams q = p;
    q.log_error = true;
    HomeokineticController plain(p), logged(q);
    VectorXd y1, y2;
    const VectorXd x0 = RandomVector(rng, s.n, -0.5, 0.5);
    const VectorXd x1 = RandomVector(rng, s.n, -0.5, 0.5);
    plain.Step(x0, y1);
    logged.Step(x0, y2);
    const MatrixXd C0 = plain.C(), h0 = plain.h();
    plain.Step(x1, y1);
    logged.Step(x1, y2);
    const double tle = plain.signals().tle;
    ASSERT_GT(tle, 0.0);
    ASSERT_DOUBLE_EQ(logged.signals().tle, tle);
    const double scale = 0.1 / (tle + 0.001);
    EXPECT_LT(RelErr(logged.C() - C0, scale * (plain.C() - C0)), 1e-12);
    EXPECT_LT(RelErr(logged.h() - h0, scale * (plain.h() - h0)), 1e-12);
    // The model update is not scaled.
    EXPECT_EQ(logged.A(), plain.A());
    EXPECT_EQ(logged.b(), plain.b());
  }
}

// -------------------------------------------------------------------------------------------
// 4. One-dimensional toy system (thesis Sec 3.2.4, docs/equations.md): x_{t+1} = α y_t + ζ_t.

struct ToyResult {
  double mean_c = 0.0;
  double mean_abs_h = 0.0;
  int h_sign_changes = 0;
  int x_sign_changes = 0;
  bool finite = true;
};

ToyResult RunToy(bool learn_bias, std::uint64_t seed, int steps) {
  HomeokineticParams p;  // n = m = 1, defaults (eps_a 0.1, clip 0.05, λ 1e-6)
  p.eps_c = 1.0;
  p.learn_bias = learn_bias;
  HomeokineticController ctl(p);
  Rng rng(seed);
  const double alpha = 1.0;
  VectorXd x = VectorXd::Zero(1), y(1);
  ToyResult r;
  double last_h = 0.0, last_x = 0.0;
  long counted = 0;
  for (int t = 0; t < steps; ++t) {
    ctl.Step(x, y);
    x(0) = alpha * y(0) + rng.Uniform(-0.02, 0.02);  // ζ uniform in (−0.02, 0.02)
    const double h = ctl.h()(0, 0);
    if (t >= steps / 2) {
      r.mean_c += ctl.C()(0, 0);
      r.mean_abs_h += std::abs(h);
      ++counted;
      if (h * last_h < 0.0) ++r.h_sign_changes;
      if (x(0) * last_x < 0.0) ++r.x_sign_changes;
    }
    last_h = h;
    last_x = x(0);
  }
  r.mean_c /= static_cast<double>(counted);
  r.mean_abs_h /= static_cast<double>(counted);
  r.finite = ctl.Finite();
  return r;
}

// Deterministic fixed point of the 1-D loop with h = 0: x = tanh(c x) and 2 c x² = 1.
double ToyFixedPointC() {
  // With x = 1/√(2c): f(c) = tanh(√(c/2)) − 1/√(2c), increasing in c; bisection on [1, 2].
  double lo = 1.0, hi = 2.0;
  for (int i = 0; i < 100; ++i) {
    const double c = 0.5 * (lo + hi);
    (std::tanh(std::sqrt(c / 2.0)) - 1.0 / std::sqrt(2.0 * c) < 0.0 ? lo : hi) = c;
  }
  return 0.5 * (lo + hi);
}

TEST(HomeokineticToy, CSettlesAboveBifurcationAndHOscillates) {
  const int steps = 100000;  // 1000 simulated seconds at 100 steps/s
  const ToyResult r = RunToy(true, 1, steps);
  std::cout << "[toy] learn_bias: mean c over the second half = " << r.mean_c << ", mean |h| = " << r.mean_abs_h
            << ", h sign changes = " << r.h_sign_changes << ", x sign changes = " << r.x_sign_changes << " ("
            << steps / 2 << " steps)\n";
  RecordProperty("toy_mean_c", std::to_string(r.mean_c));
  RecordProperty("toy_h_sign_changes", r.h_sign_changes);
  RecordProperty("toy_x_sign_changes", r.x_sign_changes);
  EXPECT_TRUE(r.finite);
  EXPECT_GT(r.mean_c, 1.15);
  EXPECT_LT(r.mean_c, 1.30);
  EXPECT_GT(r.mean_c, ToyFixedPointC());  // "slightly above 1.19" (docs/equations.md)
  EXPECT_GE(r.h_sign_changes, 20);
  EXPECT_GE(r.x_sign_changes, 20);
  EXPECT_LT(r.mean_abs_h, 0.2);  // h oscillates around 0, it does not run away
}

TEST(HomeokineticToy, WithoutBiasCReachesTheAnalyticFixedPoint) {
  const double c_star = ToyFixedPointC();
  ASSERT_NEAR(c_star, 1.19, 0.005);  // thesis: c ≈ 1.19, x ≈ ±0.648
  const ToyResult r = RunToy(false, 1, 100000);
  std::cout << "[toy] h frozen at 0: mean c = " << r.mean_c << " (fixed point " << c_star
            << "), x sign changes = " << r.x_sign_changes << "\n";
  RecordProperty("toy_nobias_mean_c", std::to_string(r.mean_c));
  EXPECT_TRUE(r.finite);
  EXPECT_NEAR(r.mean_c, c_star, 0.01);
  EXPECT_EQ(r.h_sign_changes, 0);
}

TEST(HomeokineticToy, RobustOverSeeds) {
  for (std::uint64_t seed : {2u, 3u, 4u}) {
    SCOPED_TRACE(seed);
    const ToyResult r = RunToy(true, seed, 100000);
    EXPECT_GT(r.mean_c, 1.15);
    EXPECT_LT(r.mean_c, 1.30);
    EXPECT_GE(r.h_sign_changes, 20);
    EXPECT_GE(r.x_sign_changes, 20);
  }
}

// -------------------------------------------------------------------------------------------
// 5. Step does no heap allocation after construction.

TEST(HomeokineticAllocation, StepDoesNotAllocate) {
#ifdef HOMEO_HAVE_MALLOC_HOOK
  // Self-check of the counter, so a silently inactive hook cannot pass the test.
  g_alloc_count = 0;
  g_count_allocs = true;
  VectorXd probe(64);
  g_count_allocs = false;
  ASSERT_GT(g_alloc_count.load(), 0) << "malloc hook not active";
  probe.setZero();

  Rng rng(3);
  for (const bool extended : {false, true}) {
    for (const bool log_error : {false, true}) {
      for (const Shape& s : kShapes) {
        SCOPED_TRACE(ShapeName(s, extended));
        HomeokineticParams p;
        p.m = s.m;
        p.n = s.n;
        p.extended = extended;
        p.log_error = log_error;
        HomeokineticController ctl(p);
        std::vector<VectorXd> inputs;
        for (int t = 0; t < 50; ++t) inputs.push_back(RandomVector(rng, s.n, -1.0, 1.0));
        VectorXd y(s.m);
        g_alloc_count = 0;
        g_count_allocs = true;
        for (const VectorXd& x : inputs) ctl.Step(x, y);
        g_count_allocs = false;
        EXPECT_EQ(g_alloc_count.load(), 0);
        EXPECT_TRUE(ctl.Finite());
      }
    }
  }
#else
  GTEST_SKIP() << "malloc interposition unavailable on this platform/configuration";
#endif
}

// Step with the thesis program's LWR (model.kind = "lwr", kernel = "sensor", fixed S) does no heap
// allocation either, through the ring buffer's wrap-around (docs/equations.md "LWR model").
TEST(HomeokineticAllocation, StepWithTheSensorKernelLwrDoesNotAllocate) {
#ifdef HOMEO_HAVE_MALLOC_HOOK
  Rng rng(4);
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(ShapeName(s, true));
    HomeokineticParams p;
    p.m = s.m;
    p.n = s.n;
    LwrModelParams lp;
    lp.kernel = "sensor";
    lp.window = 60;
    lp.s_fixed = 0.05;
    HomeokineticController ctl(p, MakeLwrModel(lp, s.n, s.m));
    std::vector<VectorXd> inputs;
    for (int t = 0; t < 150; ++t) inputs.push_back(RandomVector(rng, s.n, -1.0, 1.0));
    VectorXd y(s.m);
    g_alloc_count = 0;
    g_count_allocs = true;
    for (const VectorXd& x : inputs) ctl.Step(x, y);
    g_count_allocs = false;
    EXPECT_EQ(g_alloc_count.load(), 0);
    EXPECT_TRUE(ctl.Finite());
  }
#else
  GTEST_SKIP() << "malloc interposition unavailable on this platform/configuration";
#endif
}

// -------------------------------------------------------------------------------------------
// 6. Finite(), initial state, parameters, first step.

TEST(HomeokineticState, FiniteTurnsFalseWithNanInput) {
  HomeokineticParams p;
  p.m = 2;
  p.n = 2;
  {
    HomeokineticController ctl(p);
    EXPECT_TRUE(ctl.Finite());
    VectorXd y;
    ctl.Step(VectorXd::Constant(2, std::numeric_limits<double>::quiet_NaN()), y);
    EXPECT_FALSE(ctl.Finite());
  }
  {
    HomeokineticController ctl(p);
    VectorXd y;
    ctl.Step(VectorXd::Constant(2, 0.1), y);
    ctl.Step(VectorXd::Constant(2, 0.2), y);
    EXPECT_TRUE(ctl.Finite());
    VectorXd x(2);
    x << 0.1, std::numeric_limits<double>::quiet_NaN();
    ctl.Step(x, y);
    EXPECT_FALSE(ctl.Finite());
  }
  {
    HomeokineticController ctl(p);
    VectorXd y;
    ctl.Step(VectorXd::Constant(2, std::numeric_limits<double>::infinity()), y);
    ctl.Step(VectorXd::Constant(2, 0.2), y);
    EXPECT_FALSE(ctl.Finite());
  }
}

TEST(HomeokineticState, InitialValuesAndParameters) {
  HomeokineticParams p;
  p.m = 2;
  p.n = 1;
  p.c_init = 1.5;
  p.h_init = 0.1;
  p.a_init = 0.7;
  p.b_init = -0.2;
  HomeokineticController ctl(p);
  MatrixXd C0(2, 1), A0(1, 2);
  C0 << 1.5, 0.0;
  A0 << 0.7, 0.0;
  EXPECT_EQ(ctl.C(), C0);
  EXPECT_EQ(ctl.h(), MatrixXd::Constant(2, 1, 0.1));
  EXPECT_EQ(ctl.A(), A0);
  EXPECT_EQ(ctl.b(), MatrixXd::Constant(1, 1, -0.2));
  EXPECT_EQ(ctl.S(), MatrixXd::Zero(1, 1));
  EXPECT_TRUE(std::isnan(ctl.PredictionError()));

  const auto params = ctl.Parameters();
  ASSERT_EQ(params.size(), 4u);
  EXPECT_EQ(params[0].name, "controller/C");
  EXPECT_EQ(params[0].value, &ctl.C());
  EXPECT_EQ(params[1].name, "controller/h");
  EXPECT_EQ(params[1].value, &ctl.h());
  EXPECT_EQ(params[2].name, "model/A");
  EXPECT_EQ(params[2].value, &ctl.A());
  EXPECT_EQ(params[3].name, "model/b");
  EXPECT_EQ(params[3].value, &ctl.b());

  p.extended = true;
  p.m = 3;
  p.n = 3;
  HomeokineticController ext(p);
  EXPECT_EQ(ext.S(), 0.05 * MatrixXd::Identity(3, 3));
  const auto ext_params = ext.Parameters();
  ASSERT_EQ(ext_params.size(), 5u);
  EXPECT_EQ(ext_params[4].name, "model/S");
  EXPECT_EQ(ext_params[4].value, &ext.S());
}

TEST(HomeokineticState, FirstStepDoesNotLearnAndPredicts) {
  HomeokineticParams p;
  p.m = 3;
  p.n = 2;
  p.extended = true;
  p.h_init = 0.05;
  HomeokineticController ctl(p);
  const HomeokineticController fresh(p);
  VectorXd x(2), y;
  x << 0.3, -0.6;
  ctl.Step(x, y);
  EXPECT_TRUE(std::isnan(ctl.PredictionError()));
  EXPECT_EQ(ctl.C(), fresh.C());
  EXPECT_EQ(ctl.h(), fresh.h());
  EXPECT_EQ(ctl.A(), fresh.A());
  EXPECT_EQ(ctl.b(), fresh.b());
  EXPECT_EQ(ctl.S(), fresh.S());
  ASSERT_EQ(y.size(), 3);
  const VectorXd y_ref = (fresh.C() * x + fresh.h().col(0)).array().tanh().matrix();
  EXPECT_TRUE(y.isApprox(y_ref, 1e-15));
  const VectorXd xhat = fresh.A() * y_ref + fresh.b().col(0) + fresh.S() * x;
  EXPECT_TRUE(ctl.Prediction().isApprox(xhat, 1e-15));

  // Second step: the prediction error is ‖x_t − x̂_t‖².
  VectorXd x1(2);
  x1 << -0.1, 0.2;
  ctl.Step(x1, y);
  EXPECT_DOUBLE_EQ(ctl.PredictionError(), (x1 - xhat).squaredNorm());
}

TEST(HomeokineticState, RejectsBadSizes) {
  HomeokineticParams p;
  p.n = 0;
  EXPECT_THROW(HomeokineticController{p}, std::invalid_argument);
  p.n = 2;
  HomeokineticController ctl(p);
  VectorXd y;
  EXPECT_THROW(ctl.Step(VectorXd::Zero(3), y), std::invalid_argument);
}

// The direct kernel (plain loops, Cholesky; sizes compiled in for the small robots) computes what
// the Eigen reference kernel (direct_kernel = false, the implementation up to homeo-model-4)
// computes: over a long run with every option that changes the step (extended model, cause-aware
// target, damping, log error), outputs, C, h and the model agree to round-off, which the loop
// amplifies only slowly (seen: ≤ 3e-10 after 3000 steps at 24x24, ≤ 1e-15 at 4x4).
TEST(HomeokineticKernel, DirectKernelMatchesTheEigenReference) {
  struct Dims {
    int n, m;
  };
  // every (n, m) with sizes compiled in (homeokinetic.cc MakeKernel), the robots' others, and more
  const Dims dims[] = {{1, 1}, {2, 2}, {3, 1}, {3, 3}, {4, 4}, {6, 6}, {12, 12}, {24, 12}, {18, 18}, {24, 24}, {5, 3}};
  for (const Dims& d : dims)
    for (int variant = 0; variant < 2; ++variant) {
      SCOPED_TRACE(std::to_string(d.n) + "x" + std::to_string(d.m) + " variant " + std::to_string(variant));
      HomeokineticParams p;
      p.n = d.n;
      p.m = d.m;
      p.c_init = 1.2;
      if (variant == 1) {
        p.extended = true;
        p.cause_aware = 0.01;
        p.damping = 1e-5;
        p.damping_a = 1e-5;
        p.log_error = true;
        p.eps_c = 0.05;
        p.eps_a = 0.05;
      }
      HomeokineticParams q = p;
      q.direct_kernel = false;
      HomeokineticController direct(p), general(q);
      Rng rng(static_cast<std::uint64_t>(d.n * 100 + d.m + variant));
      VectorXd ys(d.m), yg(d.m), x(d.n);
      for (int t = 0; t < 3000; ++t) {
        // sensors that follow the outputs, so the loop runs through the controller's whole range
        for (int i = 0; i < d.n; ++i) x[i] = 0.7 * ys[i % d.m] * (t > 0) + rng.Uniform(-0.3, 0.3);
        direct.Step(x, ys);
        general.Step(x, yg);
        const double tol = t < 300 ? 1e-10 : 1e-7;
        if (!((ys - yg).cwiseAbs().maxCoeff() <= tol)) {
          ADD_FAILURE() << "outputs differ at step " << t << " by " << (ys - yg).cwiseAbs().maxCoeff();
          break;
        }
      }
      EXPECT_TRUE(direct.Finite());
      const auto ps = direct.Parameters(), pg = general.Parameters();
      ASSERT_EQ(ps.size(), pg.size());
      for (std::size_t k = 0; k < ps.size(); ++k) {
        SCOPED_TRACE(ps[k].name);
        ASSERT_EQ(ps[k].value->size(), pg[k].value->size());
        EXPECT_LE((*ps[k].value - *pg[k].value).cwiseAbs().maxCoeff(), 1e-7);
      }
      EXPECT_NEAR(direct.TimeLoopError(), general.TimeLoopError(), 1e-7 * (1.0 + general.TimeLoopError()));
    }
}

}  // namespace
}  // namespace homeo::learners
