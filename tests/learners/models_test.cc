// Forward models (thesis Ch. 4, docs/equations.md): Jacobians against finite differences of each model's
// own one-step map, the generic homeokinetic update against the finite-difference gradient of
// the time-loop error, RLS recovery and tracking, ESN spectral radius and echo-state washout.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <string>

#include "homeo/core/rng.h"
#include "homeo/learners/curiosity.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"
#include "homeo/learners/noise.h"

using namespace homeo;
using namespace homeo::learners;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

MatrixXd Random(Rng& rng, int rows, int cols, double lo, double hi) {
  MatrixXd r(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) r(i, j) = rng.Uniform(lo, hi);
  return r;
}
VectorXd RandomV(Rng& rng, int size, double lo, double hi) { return Random(rng, size, 1, lo, hi).col(0); }
double RelErr(const MatrixXd& a, const MatrixXd& ref) { return (a - ref).norm() / ref.norm(); }

struct Kind {
  std::string name;
  std::function<std::unique_ptr<ForwardModel>(int n, int m, Rng& rng)> make;
  /// False for the thesis program's LWR (kernel = "sensor"): its fit depends on x through the weights,
  /// which its M_x (a fixed s·I) leaves out by design (docs/equations.md "LWR model").
  bool exact_in_x = true;
};

std::vector<Kind> Kinds() {
  return {
      {"linear", [](int n, int m, Rng&) { return MakeLinearModel({}, n, m); }},
      {"linear-extended",
       [](int n, int m, Rng&) {
         LinearModelParams p;
         p.extended = true;
         return MakeLinearModel(p, n, m);
       }},
      {"rls", [](int n, int m, Rng&) { return MakeRlsModel({}, n, m); }},
      {"lwr",
       [](int n, int m, Rng&) {
         LwrModelParams p;
         p.window = 200;
         return MakeLwrModel(p, n, m);
       }},
      {"lwr-sensor",
       [](int n, int m, Rng&) {
         LwrModelParams p;
         p.kernel = "sensor";
         p.window = 200;
         p.s_fixed = 0.05;
         return MakeLwrModel(p, n, m);
       },
       false},
      {"esn",
       [](int n, int m, Rng& rng) {
         EsnModelParams p;
         p.units = 30;
         p.connectivity = 0.3;
         p.eps_a = 0.05;
         return MakeEsnModel(p, n, m, rng);
       }},
      {"esn-rls-readout",
       [](int n, int m, Rng& rng) {
         EsnModelParams p;
         p.units = 30;
         p.connectivity = 0.3;
         p.rls_readout = true;
         return MakeEsnModel(p, n, m, rng);
       }},
      {"rtrl",
       [](int n, int m, Rng& rng) {
         RtrlModelParams p;
         p.units = 8;
         p.eps_a = 0.02;
         return MakeRtrlModel(p, n, m, rng);
       }},
  };
}

// Drives a model through a few hundred learning steps on a random smooth loop, so that every
// learned weight (an ESN's reservoir readout included) is non-trivial and its state is not 0.
void Train(ForwardModel& model, Rng& rng, int steps) {
  const int n = model.n(), m = model.m();
  const MatrixXd W = Random(rng, n, m, -0.8, 0.8);
  VectorXd x = VectorXd::Zero(n), y(m), xhat(n), x_next(n);
  for (int t = 0; t < steps; ++t) {
    for (int k = 0; k < m; ++k) y[k] = std::tanh(std::sin(0.07 * t + k) + 0.3 * x[k % n]);
    model.Predict(x, y, xhat);
    x_next = (W * y).array().tanh().matrix() + 0.3 * x + RandomV(rng, n, -0.02, 0.02);
    model.Learn(x, y, x_next, x_next - xhat);
    x = x_next;
  }
}

// Closed-loop one-step map F(x) = M(x, tanh(C x + h)) of the model's current state.
VectorXd F(const ForwardModel& model, const MatrixXd& C, const VectorXd& h, const VectorXd& x) {
  VectorXd xhat(model.n());
  model.Map(x, (C * x + h).array().tanh().matrix(), xhat);
  return xhat;
}

// L = M_x + M_y G' C from the model's Linearise at (x, y(C, h)).
MatrixXd AnalyticL(ForwardModel& model, const MatrixXd& C, const VectorXd& h, const VectorXd& x) {
  const VectorXd y = (C * x + h).array().tanh().matrix();
  model.Linearise(x, y);
  const VectorXd gp = 1.0 - y.array().square();
  MatrixXd L = model.My() * gp.asDiagonal() * C;
  if (model.Mx() != nullptr) L += *model.Mx();
  return L;
}

double Tle(ForwardModel& model, const MatrixXd& C, const VectorXd& h, const VectorXd& x, const VectorXd& xi) {
  const MatrixXd L = AnalyticL(model, C, h, x);
  return L.fullPivLu().solve(xi).squaredNorm();
}

struct Shape {
  int n, m;
};
constexpr Shape kShapes[] = {{1, 1}, {2, 1}, {3, 3}, {4, 4}, {12, 12}};

}  // namespace

// L = ∂F/∂x of each model's own closed-loop map, and ∂L/∂C, ∂L/∂h (as the contractions the
// homeokinetic rule uses: χᵀ ∂L/∂θ η for random χ, η) against central differences, 1e-5 relative.
TEST(Models, JacobianAndItsDerivativesMatchFiniteDifferencesOfTheOneStepMap) {
  Rng rng(77);
  for (const Kind& kind : Kinds()) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(kind.name + " " + std::to_string(s.n) + "x" + std::to_string(s.m));
      auto model = kind.make(s.n, s.m, rng);
      Train(*model, rng, 300);
      const MatrixXd C = 0.9 * MatrixXd::Identity(s.m, s.n) + Random(rng, s.m, s.n, -0.3, 0.3);
      const VectorXd h = RandomV(rng, s.m, -0.2, 0.2);
      const VectorXd x = RandomV(rng, s.n, -0.6, 0.6);
      // L against finite differences of F.
      const double e = 1e-6;
      MatrixXd Lfd(s.n, s.n);
      for (int j = 0; j < s.n; ++j) {
        VectorXd xp = x, xm = x;
        xp[j] += e;
        xm[j] -= e;
        Lfd.col(j) = (F(*model, C, h, xp) - F(*model, C, h, xm)) / (2 * e);
      }
      const MatrixXd L = AnalyticL(*model, C, h, x);
      if (kind.exact_in_x) {
        EXPECT_LT(RelErr(L, Lfd), 1e-5) << "L\n" << L << "\nfd\n" << Lfd;
      } else {  // only M_y is exact: against finite differences of the map in y at fixed x
        const VectorXd y0 = (C * x + h).array().tanh().matrix();
        model->Linearise(x, y0);
        MatrixXd Myfd(s.n, s.m);
        VectorXd xp(s.n), xm(s.n);
        for (int k = 0; k < s.m; ++k) {
          VectorXd yp = y0, ym = y0;
          yp[k] += e;
          ym[k] -= e;
          model->Map(x, yp, xp);
          model->Map(x, ym, xm);
          Myfd.col(k) = (xp - xm) / (2 * e);
        }
        EXPECT_LT(RelErr(model->My(), Myfd), 1e-5) << "My\n" << model->My() << "\nfd\n" << Myfd;
      }
      // χᵀ (∂L/∂C_kl) η and χᵀ (∂L/∂h_k) η: analytic (μ ηᵀ − 2 (y⊙μ⊙ζ) xᵀ + (G'τ) xᵀ) vs FD of L.
      const VectorXd chi = RandomV(rng, s.n, -1, 1), eta = RandomV(rng, s.n, -1, 1);
      const VectorXd y = (C * x + h).array().tanh().matrix();
      const VectorXd gp = 1.0 - y.array().square();
      model->Linearise(x, y);
      const VectorXd mu = gp.cwiseProduct(model->My().transpose() * chi);
      const VectorXd zeta = C * eta;
      VectorXd tau(s.m);
      model->Curvature(chi, eta, gp.cwiseProduct(zeta), tau);
      const VectorXd r = -2.0 * y.cwiseProduct(mu).cwiseProduct(zeta) + gp.cwiseProduct(tau);
      const MatrixXd dC = mu * eta.transpose() + r * x.transpose();
      MatrixXd dCfd(s.m, s.n);
      VectorXd dhfd(s.m);
      for (int k = 0; k < s.m; ++k) {
        for (int l = 0; l < s.n; ++l) {
          MatrixXd Cp = C, Cm = C;
          Cp(k, l) += e;
          Cm(k, l) -= e;
          dCfd(k, l) = chi.dot((AnalyticL(*model, Cp, h, x) - AnalyticL(*model, Cm, h, x)) * eta) / (2 * e);
        }
        VectorXd hp = h, hm = h;
        hp[k] += e;
        hm[k] -= e;
        dhfd(k) = chi.dot((AnalyticL(*model, C, hp, x) - AnalyticL(*model, C, hm, x)) * eta) / (2 * e);
      }
      EXPECT_LT(RelErr(dC, dCfd), 1e-5) << "dL/dC\n" << dC << "\nfd\n" << dCfd;
      EXPECT_LT(RelErr(r, dhfd), 1e-5) << "dL/dh\n" << r << "\nfd\n" << dhfd;
    }
  }
}

// The generic homeokinetic update is −(ε_C/2) ∂E/∂(C, h) of the time-loop error E = ‖L⁻¹ξ‖², for
// every model (λ = 0; central differences of E built on each model's own L).
TEST(Models, HomeokineticUpdateIsTheTimeLoopErrorGradientForEveryModel) {
  Rng rng(78);
  double worst = 0;
  for (const Kind& kind : Kinds()) {
    for (const Shape& s : kShapes) {
      SCOPED_TRACE(kind.name + " " + std::to_string(s.n) + "x" + std::to_string(s.m));
      auto model = kind.make(s.n, s.m, rng);
      if (s.n > s.m && model->Mx() == nullptr) continue;  // L = M_y G' C has rank m < n
      Train(*model, rng, 300);
      const MatrixXd C = 1.1 * MatrixXd::Identity(s.m, s.n) + Random(rng, s.m, s.n, -0.1, 0.1);
      const VectorXd h = RandomV(rng, s.m, -0.1, 0.1);
      const VectorXd x = RandomV(rng, s.n, -0.5, 0.5);
      const VectorXd xi = RandomV(rng, s.n, -0.1, 0.1);
      MatrixXd dC;
      VectorXd dh;
      HomeokineticController::ModelGradient(C, h, *model, x, xi, 0.3, 0.0, dC, dh);
      const double e = 1e-6;
      MatrixXd gC(s.m, s.n);
      VectorXd gh(s.m);
      for (int k = 0; k < s.m; ++k) {
        for (int l = 0; l < s.n; ++l) {
          MatrixXd Cp = C, Cm = C;
          Cp(k, l) += e;
          Cm(k, l) -= e;
          gC(k, l) = (Tle(*model, Cp, h, x, xi) - Tle(*model, Cm, h, x, xi)) / (2 * e);
        }
        VectorXd hp = h, hm = h;
        hp[k] += e;
        hm[k] -= e;
        gh(k) = (Tle(*model, C, hp, x, xi) - Tle(*model, C, hm, x, xi)) / (2 * e);
      }
      const double ec = RelErr(dC / 0.3, -0.5 * gC), eh = RelErr(dh / 0.3, -0.5 * gh);
      worst = std::max({worst, ec, eh});
      EXPECT_LT(ec, 1e-5);
      EXPECT_LT(eh, 1e-5);
    }
  }
  std::cout << "[fd] worst relative error of the generic controller gradient: " << worst << "\n";
}

// RLS recovers a random 4×4 map plus bias from noisy data (σ = 0.01) to 1e-3 within 5,000
// samples; with forgetting λ < 1 it tracks a map that changes halfway.
TEST(Models, RlsRecoversALinearMapAndTracksAChange) {
  Rng rng(5);
  const int n = 4, m = 4;
  auto run = [&](double forgetting, const MatrixXd& A1, const VectorXd& b1, const MatrixXd& A2, const VectorXd& b2,
                 int steps) {
    RlsModelParams p;
    p.forgetting = forgetting;
    auto model = MakeRlsModel(p, n, m);
    VectorXd x = VectorXd::Zero(n), xhat(n);
    for (int t = 0; t < steps; ++t) {
      const MatrixXd& A = t < steps / 2 ? A1 : A2;
      const VectorXd& b = t < steps / 2 ? b1 : b2;
      const VectorXd y = RandomV(rng, m, -1, 1);
      model->Predict(x, y, xhat);
      VectorXd noise(n);
      for (int i = 0; i < n; ++i) noise[i] = 0.01 * rng.Normal();
      const VectorXd xn = A * y + b + noise;
      model->Learn(x, y, xn, xn - xhat);
      x = xn;
    }
    MatrixXd A = model->Parameters()[0].value->eval();
    VectorXd bb = model->Parameters()[1].value->col(0);
    return std::make_pair(A, bb);
  };
  const MatrixXd A1 = Random(rng, n, m, -1, 1), A2 = Random(rng, n, m, -1, 1);
  const VectorXd b1 = RandomV(rng, n, -0.5, 0.5), b2 = RandomV(rng, n, -0.5, 0.5);
  auto [A, b] = run(1.0, A1, b1, A1, b1, 5000);
  const double err = std::max((A - A1).cwiseAbs().maxCoeff(), (b - b1).cwiseAbs().maxCoeff());
  std::cout << "[rls] max error after 5000 samples: " << err << "\n";
  EXPECT_LT(err, 1e-3);
  auto [At, bt] = run(0.99, A1, b1, A2, b2, 10000);
  const double track = std::max((At - A2).cwiseAbs().maxCoeff(), (bt - b2).cwiseAbs().maxCoeff());
  auto [Af, bf] = run(1.0, A1, b1, A2, b2, 10000);
  const double stuck = std::max((Af - A2).cwiseAbs().maxCoeff(), (bf - b2).cwiseAbs().maxCoeff());
  std::cout << "[rls] after the change: lambda 0.99 error " << track << ", lambda 1 error " << stuck << "\n";
  EXPECT_LT(track, 0.02);
  EXPECT_GT(stuck, 5 * track);
}

// RTRL: with the weights held fixed (eps_a = 0), the sum of the per-step gradients it computes
// over a short sequence equals the finite-difference gradient of the sequence's loss
// Σ ½‖x_{t+1} − x̂_{t+1}‖² with respect to every recurrent weight.
TEST(Models, RtrlGradientMatchesFiniteDifferencesOfTheSequenceLoss) {
  const int n = 3, m = 2, q = 5, T = 12;
  RtrlModelParams p;
  p.units = q;
  p.eps_a = 0.0;
  Rng data(8);
  std::vector<VectorXd> xs, ys;
  for (int t = 0; t <= T; ++t) {
    xs.push_back(RandomV(data, n, -1, 1));
    ys.push_back(RandomV(data, m, -1, 1));
  }
  // Loss of the sequence for a model built from seed 4 with W perturbed at (a, c) by d.
  auto loss = [&](int a, int c, double d, MatrixXd* grad) {
    Rng rng(4);
    auto model = MakeRtrlModel(p, n, m, rng);
    MatrixXd& W = const_cast<MatrixXd&>(*model->Parameters()[0].value);
    // Non-trivial readout: V and the direct terms are learned weights; give them fixed values.
    MatrixXd& V = const_cast<MatrixXd&>(*model->Parameters()[1].value);
    Rng vr(5);
    V = Random(vr, n, q, -1, 1);
    W(a, c) += d;
    double L = 0;
    if (grad) grad->setZero(q, n + m + q + 1);
    VectorXd xhat(n);
    for (int t = 0; t < T; ++t) {
      model->Predict(xs[t], ys[t], xhat);
      const VectorXd xi = xs[t + 1] - xhat;
      L += 0.5 * xi.squaredNorm();
      model->Learn(xs[t], ys[t], xs[t + 1], xi);
      if (grad) *grad += RtrlLastGradient(*model);
    }
    return L;
  };
  MatrixXd g;
  loss(0, 0, 0.0, &g);
  MatrixXd fd(q, n + m + q + 1);
  const double e = 1e-6;
  for (int a = 0; a < q; ++a)
    for (int c = 0; c < n + m + q + 1; ++c) fd(a, c) = (loss(a, c, e, nullptr) - loss(a, c, -e, nullptr)) / (2 * e);
  std::cout << "[rtrl] gradient relative error " << RelErr(g, fd) << "\n";
  EXPECT_LT(RelErr(g, fd), 1e-6) << "rtrl\n" << g << "\nfd\n" << fd;
}

// LWR fits a piecewise-linear map better than one global linear fit (least squares over the same
// data): x = 0.8·y for y < 0 and x = −0.5·y + 0.3 for y ≥ 0 (a kink and a step at 0).
TEST(Models, LwrFitsAPiecewiseLinearMapBetterThanAGlobalLinearFit) {
  Rng rng(41);
  LwrModelParams p;
  p.window = 500;
  p.sigma = 0.2;
  auto lwr = MakeLwrModel(p, 1, 1);
  auto truth = [](double y) { return y < 0 ? 0.8 * y : -0.5 * y + 0.3; };
  VectorXd x(1), y(1), xhat(1);
  std::vector<double> ys, xs;
  for (int t = 0; t < 500; ++t) {
    y[0] = rng.Uniform(-1, 1);
    lwr->Predict(x, y, xhat);
    x[0] = truth(y[0]) + 0.01 * rng.Normal();
    lwr->Learn(x, y, x, x - xhat);
    ys.push_back(y[0]);
    xs.push_back(x[0]);
  }
  // Global least squares x ≈ a y + b over the same samples.
  MatrixXd Phi(ys.size(), 2);
  VectorXd X(ys.size());
  for (std::size_t k = 0; k < ys.size(); ++k) {
    Phi(static_cast<Eigen::Index>(k), 0) = ys[k];
    Phi(static_cast<Eigen::Index>(k), 1) = 1.0;
    X[static_cast<Eigen::Index>(k)] = xs[k];
  }
  const VectorXd ab = Phi.colPivHouseholderQr().solve(X);
  double e_lwr = 0, e_lin = 0;
  for (int i = 0; i < 200; ++i) {
    const double q = -0.95 + 1.9 * i / 199.0;
    y[0] = q;
    lwr->Map(x, y, xhat);
    e_lwr += std::pow(xhat[0] - truth(q), 2);
    e_lin += std::pow(ab[0] * q + ab[1] - truth(q), 2);
  }
  std::cout << "[lwr] mean squared error: lwr " << e_lwr / 200 << ", global linear " << e_lin / 200 << "\n";
  EXPECT_LT(e_lwr, 0.2 * e_lin);
}

// The reservoir has the spectral radius asked for; two different initial states driven by the
// same input converge (echo-state washout).
TEST(Models, EsnReservoirHasItsSpectralRadiusAndWashesOut) {
  for (double radius : {0.5, 0.9, 0.95}) {
    EsnModelParams p;
    p.spectral_radius = radius;
    Rng r1(9), r2(9);
    auto a = MakeEsnModel(p, 4, 4, r1), b = MakeEsnModel(p, 4, 4, r2);
    const MatrixXd* wss = nullptr;
    for (const auto& nm : a->FixedParameters())
      if (nm.name == "model/Wss") wss = nm.value;
    ASSERT_NE(wss, nullptr);
    EXPECT_NEAR(SpectralRadius(*wss), radius, 1e-9);
    // Different histories: b is first driven by other inputs.
    Rng in(3);
    VectorXd xhat(4);
    for (int t = 0; t < 50; ++t) b->Predict(RandomV(in, 4, -1, 1), RandomV(in, 4, -1, 1), xhat);
    const double d0 = (*a->State() - *b->State()).norm();
    double d = d0;
    for (int t = 0; t < 400; ++t) {
      const VectorXd x = RandomV(in, 4, -1, 1), y = RandomV(in, 4, -1, 1);
      a->Predict(x, y, xhat);
      b->Predict(x, y, xhat);
      d = (*a->State() - *b->State()).norm();
    }
    std::cout << "[esn] radius " << radius << ": state distance " << d0 << " -> " << d << " after 400 steps\n";
    EXPECT_GT(d0, 0.1);
    EXPECT_LT(d, 1e-6 * d0);
  }
}

// Every model drives a working controller loop on a toy plant whose motor effect has the opposite
// sign of the models' initial guess (A₀ = I) for 20,000 steps: finite, and the prediction error
// of the last 1,000 steps is within 2× the noise floor (2 × 0.05²/3) and below the first 1,000's.
TEST(Models, EveryModelLearnsInsideTheHomeokineticLoop) {
  for (const Kind& kind : Kinds()) {
    SCOPED_TRACE(kind.name);
    Rng rng(21);
    HomeokineticParams p;
    p.n = p.m = 2;
    HomeokineticController c(p, kind.make(2, 2, rng));
    VectorXd x = VectorXd::Zero(2), y(2);
    double early = 0, late = 0;
    for (int t = 0; t < 20000; ++t) {
      c.Step(x, y);
      x = -0.8 * y + 0.1 * x + RandomV(rng, 2, -0.05, 0.05);
      if (t > 0 && t <= 1000) early += c.PredictionError();
      if (t > 19000) late += c.PredictionError();
    }
    ASSERT_TRUE(c.Finite());
    std::cout << "[loop] " << kind.name << ": mean prediction error " << early / 1000 << " -> " << late / 1000 << "\n";
    EXPECT_LT(late, early);
    EXPECT_LT(late / 1000, 2.0 * 2 * 0.05 * 0.05 / 3);
  }
}

// Coloured noise (docs/equations.md eq 4.20): lag-1 autocorrelation and variance of a parameter match the
// filter's stationary values within 3 %.
TEST(ColouredNoise, Lag1AutocorrelationAndVarianceMatchTheFormula) {
  for (double tau : {1.0, 5.0, 20.0}) {
    ColouredNoiseParams p;
    p.tau = tau;
    p.amplitude = 0.7;
    Rng rng(31);
    ColouredNoiseController c(p, rng);
    VectorXd x = VectorXd::Zero(1), y(1);
    const int burn = 1000, n = 1000000;
    double s = 0, s2 = 0, s11 = 0, prev = 0;
    for (int t = 0; t < burn + n; ++t) {
      c.Step(x, y);
      const double v = c.C()(0, 0);
      if (t >= burn) {
        s += v;
        s2 += v * v;
        if (t > burn) s11 += v * prev;
      }
      prev = v;
    }
    const double mean = s / n, var = s2 / n - mean * mean;
    const double lag1 = (s11 / (n - 1) - mean * mean) / var;
    std::cout << "[noise] tau " << tau << ": variance " << var << " (theory " << ColouredNoiseController::Variance(p)
              << "), lag-1 " << lag1 << " (theory " << ColouredNoiseController::Lag1(p) << ")\n";
    EXPECT_NEAR(var, ColouredNoiseController::Variance(p), 0.03 * ColouredNoiseController::Variance(p));
    if (tau > 1)
      EXPECT_NEAR(lag1, ColouredNoiseController::Lag1(p), 0.03 * ColouredNoiseController::Lag1(p));
    else
      EXPECT_NEAR(lag1, 0.0, 0.01);  // white
    EXPECT_TRUE(std::isnan(c.PredictionError()));
    EXPECT_TRUE(std::isnan(c.Prediction()[0]));
  }
}

// Curiosity (docs/equations.md sign): with θ = 1, τ = 1, no exploratory factor and a frozen model, the
// first controller update equals ε_C · ½ ∂D/∂C for D = E_1 − E_2, E_t = ‖x_t − M(x_{t−1},
// tanh(C x_{t−1} + h))‖², by central differences: gradient ascent on the learning gain.
TEST(Curiosity, UpdateAscendsTheLearningGain) {
  const int n = 3, m = 2;
  Rng rng(13);
  LinearModelParams lp;
  lp.eps_a = 0.0;
  lp.a_init = 0.9;
  CuriosityParams cp;
  cp.n = n;
  cp.m = m;
  cp.eps_c = 0.2;
  cp.theta = 1;
  cp.tau = 1.0;
  cp.explore = false;
  cp.clip_c = 0.0;
  cp.c_init = 0.8;
  CuriosityController c(cp, MakeLinearModel(lp, n, m));
  const VectorXd x0 = RandomV(rng, n, -0.8, 0.8), x1 = RandomV(rng, n, -0.8, 0.8), x2 = RandomV(rng, n, -0.8, 0.8);
  VectorXd y(m);
  const MatrixXd C0 = c.C();
  c.Step(x0, y);
  c.Step(x1, y);
  EXPECT_EQ(c.C(), C0);  // θ + 1 errors are needed before the first update
  c.Step(x2, y);
  const MatrixXd dC = c.C() - C0;
  const MatrixXd A = 0.9 * MatrixXd::Identity(n, m);
  auto E = [&](const MatrixXd& C, const VectorXd& xp, const VectorXd& xt) {
    return (xt - A * (C * xp).array().tanh().matrix()).squaredNorm();
  };
  MatrixXd dD(m, n);
  const double e = 1e-6;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      MatrixXd Cp = C0, Cm = C0;
      Cp(i, j) += e;
      Cm(i, j) -= e;
      dD(i, j) = ((E(Cp, x0, x1) - E(Cp, x1, x2)) - (E(Cm, x0, x1) - E(Cm, x1, x2))) / (2 * e);
    }
  EXPECT_LT(RelErr(dC, cp.eps_c * 0.5 * dD), 1e-6) << "dC\n" << dC << "\nascent\n" << cp.eps_c * 0.5 * dD;
  EXPECT_DOUBLE_EQ(c.LearningGain(), E(C0, x0, x1) - E(C0, x1, x2));
}
