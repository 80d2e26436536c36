// Doya's continuous-time actor-critic (docs/rl.md): the NGnet, the squashing, the σ schedule, the
// TD error, trace and critic update, the actor update and its pairing, the exploration noise and
// determinism, each against a known answer (docs/rl.md "Unit tests", U1–U12).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/actor_critic.h"

using namespace homeo;
using namespace homeo::learners;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kPi = std::numbers::pi;

VectorXd V1(double a) { return VectorXd::Constant(1, a); }
VectorXd V2(double a, double b) {
  VectorXd v(2);
  v << a, b;
  return v;
}

// The pendulum's net: 15 periodic centres over θ ∈ [−π, π), 15 over ω ∈ [−2π, 2π].
Ngnet PendulumNet() { return Ngnet({{15, -kPi, kPi, true}, {15, -2 * kPi, 2 * kPi, false}}); }
// A single basis (b ≡ 1): a state-less learner.
Ngnet SingleBasis() { return Ngnet({{1, 0, 1, true}}); }

VectorXd Act(const Ngnet& net, const VectorXd& x) {
  VectorXd b;
  net.Activations(x, b);
  return b;
}

// A torque-limited pendulum (θ from upright, Doya's plant), semi-implicit Euler, 2 substeps per
// Δt = 0.02: a closed loop whose states depend on the learner's actions.
struct Pendulum {
  double theta = kPi - 0.1, omega = 0;
  void Advance(double u) {
    for (int i = 0; i < 2; ++i) {
      omega += 0.01 * (-0.01 * omega + 9.8 * std::sin(theta) + 5.0 * u);
      theta += 0.01 * omega;
    }
  }
  VectorXd State() const { return V2(std::remainder(theta, 2 * kPi), omega); }
  double Reward() const { return std::cos(theta); }
};

// Bandit of U10/U11 through the learner: one basis, u = s(A + σ n), n ~ N(0, 1) afresh each
// step (per-step noise with τ_n = Δt), σ constant, r_k = −(u_{k−1} − 0.3)² (sign = −1: the
// mirrored objective). TD(0) with η_V = 25: V/τ is a running mean of r with rate η_V·Δt²/τ =
// 0.01, so δ_k = r_k − r̄; η_A·Δt = 0.05.
ActorCriticParams BanditParams(double sigma) {
  ActorCriticParams p;
  p.dt = 0.02;
  p.tau = 1.0;
  p.kappa = 0.02;
  p.critic_rate = 25.0;
  p.actor_rate = 2.5;
  p.sigma0 = sigma;
  p.v0 = 100;  // V ≤ 0 < V_0: σ = σ_0 throughout
  p.v1 = 101;
  p.noise_mode = NoiseMode::kPerStep;
  p.noise_tau = 0.02;
  return p;
}
double RunBandit(std::uint64_t seed, double a0, int steps, double sign = 1.0, double sigma = 0.3) {
  Rng rng(seed);
  ActorCritic ac(BanditParams(sigma), SingleBasis(), 1, rng);
  ac.SetWeights(VectorXd::Zero(1), MatrixXd::Constant(1, 1, a0));
  ac.BeginEpisode();
  const VectorXd x = V1(0.0);
  VectorXd u;
  double r = 0;
  for (int k = 0; k <= steps; ++k) {
    ac.Step(x, r, u);
    r = -sign * (u[0] - 0.3) * (u[0] - 0.3);
  }
  return ac.ActorWeights()(0, 0);
}

// E[r](A) = −E[(s(A + σ n) − 0.3)²], n ~ N(0, 1), by the trapezoid rule on ±10 sd.
double ExpectedBanditReward(double a, double sigma) {
  const int n = 4000;
  const double h = 20.0 / n;
  double sum = 0;
  for (int i = 0; i <= n; ++i) {
    const double z = -10 + i * h;
    const double w = (i == 0 || i == n ? 0.5 : 1.0) * std::exp(-0.5 * z * z) / std::sqrt(2 * kPi);
    const double d = Squash(a + sigma * z) - 0.3;
    sum -= w * d * d;
  }
  return sum * h;
}
double BanditOptimum(double sigma) {  // golden-section search on [−1, 2]
  double lo = -1, hi = 2;
  const double g = (std::sqrt(5.0) - 1) / 2;
  while (hi - lo > 1e-7) {
    const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    if (ExpectedBanditReward(a, sigma) > ExpectedBanditReward(b, sigma))
      hi = b;
    else
      lo = a;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// U1 NGnet normalisation.

TEST(Ngnet, U1SumsToOneIsNonNegativeAndFiniteAlsoFarOutsideTheGrid) {
  const Ngnet net = PendulumNet();
  ASSERT_EQ(net.Size(), 225);
  Rng rng(11);
  VectorXd b;
  double worst = 0;
  for (int i = 0; i < 1000; ++i) {
    double theta = rng.Uniform(-3 * kPi, 3 * kPi), omega = rng.Uniform(-8, 8);
    if (i % 4 == 1) omega = i % 8 == 1 ? 100 : -100;
    if (i % 10 == 3) theta = i % 20 == 3 ? 100 : -100;
    if (i == 7) omega = 1e6;
    net.Activations(V2(theta, omega), b);
    ASSERT_TRUE(b.allFinite()) << theta << " " << omega;
    ASSERT_GE(b.minCoeff(), 0.0);
    worst = std::max(worst, std::abs(b.sum() - 1));
  }
  EXPECT_LT(worst, 1e-12);
  // Far outside the ω range the output is flat: the edge column of bases takes everything.
  net.Activations(V2(0.3, 100), b);
  double edge = 0;
  for (int k = 14; k < 225; k += 15) edge += b[k];
  EXPECT_NEAR(edge, 1.0, 1e-12);
}

// b against the formula written out directly per basis (Centre(k), the wrapped distance by
// std::remainder plus the images of a periodic centre, which matter in the second net: 4 centres
// of width 0.7 spacings on a period, the next image at e^−8 of the nearest), which also pins the
// index order (last axis fastest) and the centre layout.
TEST(Ngnet, U1MatchesTheUnfactorisedFormulaAndItsCentreLayout) {
  struct Case {
    std::vector<NgnetAxis> axes;
    double width;
  };
  const std::vector<Case> cases = {
      {{{15, -kPi, kPi, true}, {15, -2 * kPi, 2 * kPi, false}}, 1.0},
      {{{3, 0, 1, false}, {4, -1, 1, true}, {2, 0, 2, false}}, 0.7},
  };
  Rng rng(5);
  for (const Case& c : cases) {
    const Ngnet net(c.axes, c.width);
    VectorXd b, a(net.Size()), x(net.Dimensions());
    for (int t = 0; t < 200; ++t) {
      for (int d = 0; d < net.Dimensions(); ++d) {
        const auto& ax = c.axes[d];
        x[d] = rng.Uniform(ax.lo - 0.5 * (ax.hi - ax.lo), ax.hi + 0.5 * (ax.hi - ax.lo));
      }
      for (int k = 0; k < net.Size(); ++k) {
        const VectorXd ck = net.Centre(k);
        a[k] = 1;
        for (int d = 0; d < net.Dimensions(); ++d) {
          const auto& ax = c.axes[d];
          const double s = c.width * ax.Spacing(), period = ax.hi - ax.lo;
          if (ax.periodic) {  // the wrapped Gaussian: every image of the centre
            const double diff = std::remainder(x[d] - ck[d], period);
            double g = 0;
            for (int m = -5; m <= 5; ++m) g += std::exp(-std::pow((diff + m * period) / s, 2));
            a[k] *= g;
          } else {
            a[k] *= std::exp(-std::pow((x[d] - ck[d]) / s, 2));
          }
        }
      }
      net.Activations(x, b);
      ASSERT_LT((b - a / a.sum()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
  const Ngnet net = PendulumNet();
  EXPECT_NEAR(net.Axes()[0].Spacing(), 2 * kPi / 15, 1e-15);
  EXPECT_NEAR(net.Axes()[1].Spacing(), 4 * kPi / 14, 1e-15);
  EXPECT_NEAR((net.Centre(0) - V2(-kPi, -2 * kPi)).norm(), 0, 1e-15);
  EXPECT_NEAR((net.Centre(1) - V2(-kPi, -2 * kPi + 4 * kPi / 14)).norm(), 0, 1e-14);
  EXPECT_NEAR((net.Centre(15) - V2(-kPi + 2 * kPi / 15, -2 * kPi)).norm(), 0, 1e-14);
  EXPECT_NEAR((net.Centre(224) - V2(kPi - 2 * kPi / 15, 2 * kPi)).norm(), 0, 1e-14);
}

TEST(ActorCritic, U1ConstantWeightsGiveAConstantValueAndTheValueGradientIsB) {
  Rng rng(3);
  ActorCriticParams p;
  p.init_weights = 1.0;
  ActorCritic ac(p, PendulumNet(), 2, rng);
  const int K = ac.Net().Size();
  const VectorXd w0 = ac.CriticWeights();
  const MatrixXd wa0 = ac.ActorWeights();
  VectorXd a;
  for (int t = 0; t < 20; ++t) {
    const VectorXd x = V2(rng.Uniform(-4, 4), t % 5 == 0 ? 100.0 : rng.Uniform(-7, 7));
    const VectorXd b = Act(ac.Net(), x);
    // ∂V/∂w_k and ∂A_j/∂w^A_jk by central differences.
    const double h = 1e-6;
    for (int i = 0; i < 12; ++i) {
      const int k = i < 2 ? (i == 0 ? 0 : K - 1) : static_cast<int>(rng.Uniform01() * K);
      VectorXd wp = w0, wm = w0;
      wp[k] += h;
      wm[k] -= h;
      ac.SetWeights(wp, wa0);
      const double vp = ac.Value(x);
      ac.SetWeights(wm, wa0);
      const double vm = ac.Value(x);
      EXPECT_NEAR((vp - vm) / (2 * h), b[k], 1e-8);
      MatrixXd ap = wa0, am = wa0;
      ap(1, k) += h;
      am(1, k) -= h;
      ac.SetWeights(w0, ap);
      ac.Policy(x, a);
      const double pp = a[1];
      ac.SetWeights(w0, am);
      ac.Policy(x, a);
      EXPECT_NEAR((pp - a[1]) / (2 * h), b[k], 1e-8);
    }
    ac.SetWeights(w0, wa0);
    ac.Policy(x, a);
    EXPECT_NEAR((a - wa0 * b).cwiseAbs().maxCoeff(), 0, 1e-12);
    EXPECT_NEAR(ac.Value(x), w0.dot(b), 1e-12);
  }
  ac.SetWeights(VectorXd::Constant(K, 0.37), MatrixXd::Constant(2, K, -1.5));
  for (int t = 0; t < 300; ++t) {
    const VectorXd x = V2(rng.Uniform(-20, 20), t % 3 == 0 ? -100.0 : rng.Uniform(-9, 9));
    EXPECT_NEAR(ac.Value(x), 0.37, 1e-12);
    ac.Policy(x, a);
    EXPECT_NEAR(a[0], -1.5, 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// U2 Periodicity.

TEST(Ngnet, U2PeriodicAxisIsPeriodicIncludingPlusMinusPi) {
  const Ngnet net = PendulumNet();
  Rng rng(21);
  double worst = 0;
  for (int t = 0; t < 500; ++t) {
    const double theta = t == 0 ? kPi : t == 1 ? -kPi : rng.Uniform(-kPi, kPi), omega = rng.Uniform(-7, 7);
    const VectorXd b = Act(net, V2(theta, omega));
    worst = std::max(worst, (Act(net, V2(theta + 2 * kPi, omega)) - b).cwiseAbs().maxCoeff());
    worst = std::max(worst, (Act(net, V2(theta - 4 * kPi, omega)) - b).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-12);
  for (double omega : {-3.0, 0.0, 1.7}) {
    EXPECT_LT((Act(net, V2(kPi, omega)) - Act(net, V2(-kPi, omega))).cwiseAbs().maxCoeff(), 1e-12);
    // Continuous across the seam.
    EXPECT_LT((Act(net, V2(kPi - 1e-9, omega)) - Act(net, V2(-kPi + 1e-9, omega))).cwiseAbs().maxCoeff(), 1e-8);
  }
  // A non-periodic axis is not periodic (the test above can fail).
  const Ngnet flat({{15, -kPi, kPi, false}});
  EXPECT_GT((Act(flat, V1(0.5 + 2 * kPi)) - Act(flat, V1(0.5))).cwiseAbs().maxCoeff(), 0.5);
}

TEST(Ngnet, U2AccumulatedAngleGivesTheWrappedAnglesActivations) {
  const Ngnet net = PendulumNet();
  double worst = 0;
  for (double spin : {2.1, -3.3}) {
    for (int k = 0; k <= 1000; ++k) {  // 20 s: up to 10.5 turns
      const double t = 0.02 * k, acc = 0.3 + spin * t, omega = 0.5 * std::sin(t);
      const double wrapped = std::remainder(acc, 2 * kPi);
      worst = std::max(worst, (Act(net, V2(acc, omega)) - Act(net, V2(wrapped, omega))).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-12);
}

// With few, wide periodic bases the next images of a centre matter: b is the wrapped Gaussian
// (the sum over all images), smooth at the antipode of a centre. The nearest image alone would
// leave a kink there (slopes of opposite sign on the two sides).
TEST(Ngnet, U2FewWidePeriodicBasesAreTheWrappedGaussianAndSmoothAtTheSeam) {
  const Ngnet net({{3, 0, 1, true}}, 1.5);  // s = 0.5, period 1
  const double s = 0.5;
  auto wrapped = [&](double x) {
    VectorXd a(3);
    for (int i = 0; i < 3; ++i) {
      a[i] = 0;
      for (int m = -30; m <= 30; ++m) {
        const double z = (x - i / 3.0 + m) / s;
        a[i] += std::exp(-z * z);
      }
    }
    return VectorXd(a / a.sum());
  };
  for (double x = -2; x <= 2; x += 0.01) EXPECT_LT((Act(net, V1(x)) - wrapped(x)).cwiseAbs().maxCoeff(), 1e-12);
  const double h = 1e-5, seam = 0.5;  // the antipode of the centre at 0
  const VectorXd left = (Act(net, V1(seam - h)) - Act(net, V1(seam - 2 * h))) / h;
  const VectorXd right = (Act(net, V1(seam + 2 * h)) - Act(net, V1(seam + h))) / h;
  EXPECT_LT((left - right).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_GT(left.cwiseAbs().maxCoeff(), 0.1);  // the slope is not trivially 0 there
}

TEST(Ngnet, RejectsInvalidAxes) {
  EXPECT_THROW(Ngnet({}), std::invalid_argument);
  EXPECT_THROW(Ngnet({{1, 0, 1, false}}), std::invalid_argument);
  EXPECT_THROW(Ngnet({{0, 0, 1, true}}), std::invalid_argument);
  EXPECT_THROW(Ngnet({{5, 1, 1, false}}), std::invalid_argument);
  EXPECT_THROW(Ngnet({{5, 0, 1, false}}, 0.0), std::invalid_argument);
  const Ngnet net = PendulumNet();
  VectorXd b;
  EXPECT_THROW(net.Activations(V1(0.0), b), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// U3 Squash.

TEST(Squash, U3KnownValuesOddnessLimitsAndInverse) {
  EXPECT_EQ(Squash(0.0), 0.0);
  EXPECT_NEAR((Squash(1e-6) - Squash(-1e-6)) / 2e-6, 1.0, 1e-9);
  EXPECT_NEAR(Squash(1.0), 0.6390929, 5e-8);
  EXPECT_NEAR(Squash(1e6), 1.0, 1e-6);
  EXPECT_NEAR(Squash(-1e6), -1.0, 1e-6);
  EXPECT_LE(std::abs(Squash(1e300)), 1.0);
  double prev = -2;
  for (double z = -5; z <= 5; z += 0.01) {
    EXPECT_EQ(Squash(-z), -Squash(z));
    EXPECT_GT(Squash(z), prev);
    prev = Squash(z);
    EXPECT_NEAR(SquashInverse(Squash(z)), z, 1e-12);
  }
  EXPECT_NEAR(SquashInverse(0.6390929), 1.0, 1e-6);
  EXPECT_TRUE(std::isinf(SquashInverse(1.0)) && SquashInverse(1.0) > 0);
  EXPECT_TRUE(std::isinf(SquashInverse(-1.0)) && SquashInverse(-1.0) < 0);
}

// ---------------------------------------------------------------------------------------------
// U4 σ schedule.

TEST(ActorCritic, U4SigmaSchedule) {
  ActorCriticParams doya;  // V_0 = 0, V_1 = 1, σ_0 = 0.5
  EXPECT_EQ(ActorCritic::Sigma(doya, 0.0), 0.5);
  EXPECT_EQ(ActorCritic::Sigma(doya, -3.0), 0.5);
  EXPECT_EQ(ActorCritic::Sigma(doya, 1.0), 0.0);
  EXPECT_EQ(ActorCritic::Sigma(doya, 2.0), 0.0);
  EXPECT_NEAR(ActorCritic::Sigma(doya, 0.5), 0.25, 1e-15);
  EXPECT_NEAR(ActorCritic::Sigma(doya, 0.25), 0.375, 1e-15);
  ActorCriticParams thesis;
  thesis.v0 = -1;
  EXPECT_NEAR(ActorCritic::Sigma(thesis, 0.0), 0.25, 1e-15);
  EXPECT_EQ(ActorCritic::Sigma(thesis, -1.0), 0.5);
  EXPECT_EQ(ActorCritic::Sigma(thesis, 1.0), 0.0);
}

// In Step, σ_k comes from V(x_k) before this step's update, and u_k = s(A(x_k) + σ_k n_k) with
// the actor weights after it.
TEST(ActorCritic, U4StepUsesTheValueBeforeItsUpdateAndTheUpdatedActor) {
  Rng rng(8);
  ActorCriticParams p;
  p.v0 = -0.3;
  p.v1 = 0.3;
  p.critic_rate = 5;
  p.init_weights = 0.3;
  ActorCritic ac(p, PendulumNet(), 1, rng);
  Pendulum plant;
  VectorXd u, a;
  int differs = 0;
  ac.BeginEpisode();
  for (int k = 0; k < 500; ++k) {
    const VectorXd x = plant.State();
    const double before = ac.Value(x);
    ac.Step(x, plant.Reward(), u);
    ASSERT_EQ(ac.LastValue(), before);
    ASSERT_EQ(ac.LastSigma(), ActorCritic::Sigma(p, before));
    ac.Policy(x, a);
    ASSERT_NEAR(u[0], Squash(a[0] + ac.LastSigma() * ac.Noise()[0]), 1e-14);
    if (std::abs(ActorCritic::Sigma(p, ac.Value(x)) - ac.LastSigma()) > 1e-6) ++differs;
    plant.Advance(u[0]);
  }
  EXPECT_GT(differs, 50);  // the post-update value would have given another σ
}

// ---------------------------------------------------------------------------------------------
// U5 TD error (Euler).

TEST(ActorCritic, U5TdErrorIsNinePointThree) {
  ActorCriticParams p;  // Δt = 0.02, τ = 1
  EXPECT_NEAR(ActorCritic::TdError(p, -0.2, 0.3, 0.5), 9.3, 1e-12);
  // Through Step: two bases, each state far out on one side (b one-hot to 1e−40).
  Rng rng(1);
  ActorCritic ac(p, Ngnet({{2, -1, 1, false}}), 1, rng);
  ac.SetWeights(V2(0.3, 0.5), MatrixXd::Zero(1, 2));
  VectorXd u;
  ac.BeginEpisode();
  ac.Step(V1(-100), 123.0, u);
  EXPECT_EQ(ac.LastTdError(), 0.0);  // no TD pair on an episode's first step
  EXPECT_EQ(ac.CriticWeights(), V2(0.3, 0.5));
  ac.Step(V1(100), -0.2, u);
  EXPECT_NEAR(ac.LastValue(), 0.5, 1e-15);
  EXPECT_NEAR(ac.LastTdError(), 9.3, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// U6 Trace scaling.

TEST(ActorCritic, U6TraceFollowsPointOneTimesOneMinusPointEightToTheK) {
  Rng rng(2);
  ActorCriticParams p;  // Δt = 0.02, κ = 0.1
  ActorCritic ac(p, SingleBasis(), 1, rng);
  VectorXd u, w = ac.CriticWeights();
  ac.BeginEpisode();
  ac.Step(V1(0), 0.5, u);
  EXPECT_EQ(ac.Trace()[0], 0.0);
  for (int k = 1; k <= 40; ++k) {
    ac.Step(V1(0), 0.5, u);
    const double expect = 0.1 * (1 - std::pow(0.8, k));
    ASSERT_NEAR(ac.Trace()[0], expect, 1e-15) << k;
    // w ← w + η_V·Δt·δ·e
    ASSERT_NEAR(ac.CriticWeights()[0] - w[0], p.critic_rate * p.dt * ac.LastTdError() * ac.Trace()[0], 1e-15);
    w = ac.CriticWeights();
    if (k == 20) {
      EXPECT_GT(0.1 - ac.Trace()[0], 1e-3);  // not yet within 1 %
    }
    if (k == 21) {
      EXPECT_LT(0.1 - ac.Trace()[0], 1e-3);  // within 1 % after 21 steps
    }
  }
}

TEST(ActorCritic, U6KappaEqualToDtIsTdZero) {
  Rng rng(4);
  ActorCriticParams p;
  p.kappa = p.dt;
  p.critic_rate = 3;
  p.init_weights = 0.2;
  ActorCritic ac(p, PendulumNet(), 1, rng);
  Pendulum plant;
  VectorXd u, x_prev;
  ac.BeginEpisode();
  for (int k = 0; k < 300; ++k) {
    const VectorXd x = plant.State(), w = ac.CriticWeights();
    ac.Step(x, plant.Reward(), u);
    if (k > 0) {
      const VectorXd b_prev = Act(ac.Net(), x_prev);
      ASSERT_LT((ac.Trace() - p.dt * b_prev).cwiseAbs().maxCoeff(), 1e-16);
      const VectorXd dw = p.critic_rate * p.dt * p.dt * ac.LastTdError() * b_prev;
      ASSERT_LT((ac.CriticWeights() - w - dw).cwiseAbs().maxCoeff(), 1e-14);
    }
    x_prev = x;
    plant.Advance(u[0]);
  }
}

// ---------------------------------------------------------------------------------------------
// U7 Constant reward.

// The limit does not depend on the dynamics, but the rate does: TD's slow modes (weight patterns
// that V barely shows, such as alternating weights) take long on paths that revisit states
// rarely. The test uses the single-basis learner and the U8 cycle, where 2000 s are plenty.
TEST(ActorCritic, U7ConstantRewardGivesCTimesTau) {
  for (double tau : {1.0, 2.0}) {
    ActorCriticParams p;
    p.tau = tau;
    p.critic_rate = 5;
    p.actor_rate = 0;
    VectorXd u;
    {
      Rng rng(6);
      ActorCritic ac(p, SingleBasis(), 1, rng);
      ac.BeginEpisode();
      for (int k = 0; k < 20000; ++k) ac.Step(V1(0), 0.7, u);  // 400 s
      std::cout << "[U7] single basis, tau = " << tau << ": |V − c·τ| = " << std::abs(ac.Value(V1(0)) - 0.7 * tau)
                << "\n";
      EXPECT_NEAR(ac.Value(V1(0)), 0.7 * tau, 1e-3);
    }
    Rng rng(6);
    ActorCritic ac(p, Ngnet({{30, -kPi, kPi, true}}), 1, rng);
    ac.BeginEpisode();
    for (int k = 0; k < 100000; ++k) ac.Step(V1(0.02 * k), 0.7, u);  // 2000 s round the cycle φ̇ = 1
    double worst = 0;
    for (int i = 0; i < 100; ++i) worst = std::max(worst, std::abs(ac.Value(V1(-kPi + 2 * kPi * i / 100)) - 0.7 * tau));
    std::cout << "[U7] cycle, tau = " << tau << ": max |V − c·τ| over 100 phases = " << worst << "\n";
    EXPECT_LT(worst, 1e-3);
  }
  // The Euler fixed point is exact: with w ≡ c·τ, δ = 0 and nothing moves, here on the closed-loop
  // pendulum (states that depend on the learner's actions).
  for (double tau : {1.0, 2.0}) {
    Rng rng(6);
    ActorCriticParams p;
    p.tau = tau;
    ActorCritic ac(p, PendulumNet(), 1, rng);
    const VectorXd w = VectorXd::Constant(ac.Net().Size(), 0.7 * tau);
    ac.SetWeights(w, MatrixXd::Zero(1, ac.Net().Size()));
    Pendulum plant;
    VectorXd u;
    ac.BeginEpisode();
    for (int k = 0; k < 500; ++k) {
      ac.Step(plant.State(), 0.7, u);
      ASSERT_LT(std::abs(ac.LastTdError()), 1e-12);
      plant.Advance(u[0]);
    }
    EXPECT_LT((ac.CriticWeights() - w).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// U8 Analytic value on a cyclic state: φ̇ = Ω = 1, r = cos φ, τ = 1 ⇒ V(φ) = (cos φ − sin φ)/2.

TEST(ActorCritic, U8AnalyticValueOnACycle) {
  struct Setting {
    double kappa, rate, seconds;
  };
  for (const Setting s : {Setting{0.1, 1, 2000}, Setting{1.0, 1, 400}, Setting{0.02, 25, 1000}}) {
    Rng rng(9);
    ActorCriticParams p;
    p.kappa = s.kappa;
    p.critic_rate = s.rate;
    p.actor_rate = 0;
    ActorCritic ac(p, Ngnet({{30, -kPi, kPi, true}}), 1, rng);
    VectorXd u;
    const int steps = static_cast<int>(std::lround(s.seconds / p.dt));
    ac.BeginEpisode();
    for (int k = 0; k <= steps; ++k) {
      const double phi = k * p.dt;  // the accumulated phase: the net wraps it
      ac.Step(V1(phi), std::cos(phi), u);
    }
    double worst = 0;
    for (int i = 0; i < 100; ++i) {
      const double phi = -kPi + 2 * kPi * i / 100;
      worst = std::max(worst, std::abs(ac.Value(V1(phi)) - 0.5 * (std::cos(phi) - std::sin(phi))));
    }
    std::cout << "[U8] kappa = " << s.kappa << ", eta_V = " << s.rate << ", " << s.seconds
              << " s: max |V − V_analytic| = " << worst << "\n";
    EXPECT_LT(worst, 0.02);
  }
}

// ---------------------------------------------------------------------------------------------
// U9 Discrete equivalence with textbook accumulating-trace TD(λ) (Sutton & Barto's semi-gradient
// TD(λ)): reward r·Δt, γ = 1 − Δt/τ, γλ = 1 − Δt/κ, step size α = η_V·Δt, written independently
// here on the same linear features.

TEST(ActorCritic, U9EqualsTextbookTdLambdaOnARandomChain) {
  struct Features {
    Ngnet net;
    std::vector<double> positions;
    bool one_hot;  // the textbook side uses exact unit vectors
  };
  Rng setup(77);
  std::vector<double> random_positions;
  for (int s = 0; s < 5; ++s) random_positions.push_back(setup.Uniform(-1.2, 1.2));
  const std::vector<Features> cases = {
      {Ngnet({{5, 0, 4, false}}, 0.1), {0, 1, 2, 3, 4}, true},     // neighbours at e^−100
      {Ngnet({{5, -1, 1, false}}, 1.0), random_positions, false},  // overlapping linear features
  };
  for (const Features& f : cases) {
    Rng rng(13);
    MatrixXd P(5, 5), R(5, 5);  // transition probabilities and rewards r(s, s')
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) {
        P(i, j) = 0.1 + rng.Uniform01();
        R(i, j) = rng.Uniform(-1, 1) + 0.4 * (i - 2);  // state-dependent, so the values differ
      }
      P.row(i) /= P.row(i).sum();
    }
    std::vector<VectorXd> phi;
    for (int s = 0; s < 5; ++s)
      phi.push_back(f.one_hot ? VectorXd(VectorXd::Unit(5, s)) : Act(f.net, V1(f.positions[s])));

    ActorCriticParams p;
    p.dt = 0.02;
    p.tau = 1.0;
    p.kappa = 0.1;
    p.critic_rate = 5.0;
    ActorCritic ac(p, f.net, 1, rng);
    const double gamma = 1 - p.dt / p.tau, gamma_lambda = 1 - p.dt / p.kappa, alpha = p.critic_rate * p.dt;
    VectorXd w = VectorXd::Zero(5), z(5), u;
    double worst = 0, scale = 0;
    for (int episode = 0; episode < 6; ++episode) {
      int s = static_cast<int>(rng.Uniform01() * 5);
      ac.BeginEpisode();
      ac.Step(V1(f.positions[s]), 0.0, u);
      z.setZero();
      const int length = 300 + 50 * episode;
      for (int t = 0; t < length; ++t) {
        double c = rng.Uniform01();
        int next = 0;
        while (next < 4 && c >= P(s, next)) c -= P(s, next++);
        // Textbook: z ← γλz + ∇v(S); δ = R + γ v(S') − v(S); w ← w + αδz.
        z = gamma_lambda * z + phi[s];
        const double delta = R(s, next) * p.dt + gamma * w.dot(phi[next]) - w.dot(phi[s]);
        w += alpha * delta * z;
        // The learner, the last transition through EndEpisode.
        if (t + 1 < length)
          ac.Step(V1(f.positions[next]), R(s, next), u);
        else
          ac.EndEpisode(V1(f.positions[next]), R(s, next));
        worst = std::max(worst, (ac.CriticWeights() - w).cwiseAbs().maxCoeff());
        s = next;
      }
      scale = std::max(scale, w.cwiseAbs().maxCoeff());
    }
    std::cout << "[U9] " << (f.one_hot ? "one-hot" : "linear") << " features: max |w − w_TD(λ)| = " << worst
              << " (max |w| = " << scale << ")\n";
    EXPECT_LT(worst, 1e-12);
    EXPECT_GT(scale, 0.1);  // the weights did learn something
  }
}

// ---------------------------------------------------------------------------------------------
// U10 Actor sign on the bandit.

TEST(ActorCritic, U10BanditOptimumByQuadrature) {
  const double a03 = BanditOptimum(0.3), a005 = BanditOptimum(0.05);
  std::cout << "[U10] optimum of E[r](A): sigma = 0.3: " << a03 << ", sigma = 0.05: " << a005
            << " (s^-1(0.3) = " << SquashInverse(0.3) << ")\n";
  EXPECT_NEAR(a03, 0.461, 1e-3);
  EXPECT_NEAR(a005, 0.329, 1e-3);
}

TEST(ActorCritic, U10ActorClimbsTheBanditToItsNoiseSmoothedOptimum) {
  double mean = 0, lo = 1e9, hi = -1e9;
  for (int seed = 1; seed <= 20; ++seed) {
    const double a = RunBandit(seed, 0.0, 20000);
    mean += a / 20;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  }
  std::cout << "[U10] mean A over 20 seeds = " << mean << " (per seed " << lo << " … " << hi << ")\n";
  EXPECT_GE(mean, 0.43);
  EXPECT_LE(mean, 0.50);
  // From both sides of A* = 0.461 the update moves A towards it: within 3000 steps the distance
  // is at least halved, and after 20,000 steps A is near A*.
  for (double a0 : {-1.0, 2.0}) {
    double early = 0, late = 0;
    for (int seed = 1; seed <= 5; ++seed) {
      early += RunBandit(100 * (a0 < 0 ? 1 : 2) + seed, a0, 3000) / 5;
      late += RunBandit(100 * (a0 < 0 ? 1 : 2) + seed, a0, 20000) / 5;
    }
    std::cout << "[U10] from A = " << a0 << ": mean A over 5 seeds after 3000 steps " << early << ", after 20000 "
              << late << "\n";
    EXPECT_LT(std::abs(early - 0.461), 0.5 * std::abs(a0 - 0.461));
    EXPECT_LT(std::abs(late - 0.461), 0.1);
  }
  // Mutation check: the mirrored objective (r → −r flips δ, i.e. the update's sign) runs away.
  double m = 0;
  for (int seed = 1; seed <= 5; ++seed) m += RunBandit(seed, 0.0, 20000, -1.0) / 5;
  std::cout << "[U10] flipped sign: mean A over 5 seeds = " << m << "\n";
  EXPECT_GT(std::abs(m), 3.0);
}

// ---------------------------------------------------------------------------------------------
// U11 Pairing: the actor update at step k uses n_{k−1} and b(x_{k−1}).

TEST(ActorCritic, U11ActorUpdateUsesThePreviousStepsNoiseAndBasis) {
  Rng rng(31);
  ActorCriticParams p = BanditParams(0.3);
  p.actor_rate = 1.0;
  ActorCritic ac(p, Ngnet({{5, -1, 1, false}}), 2, rng);
  Rng states(32);
  VectorXd u, x_prev, n_prev;
  double r = 0;
  ac.BeginEpisode();
  for (int k = 0; k < 2000; ++k) {
    const VectorXd x = V1(states.Uniform(-1, 1));
    const MatrixXd wa = ac.ActorWeights();
    ac.Step(x, r, u);
    const MatrixXd dwa = ac.ActorWeights() - wa;
    if (k > 0) {
      const MatrixXd right = p.actor_rate * p.dt * ac.LastTdError() * n_prev * Act(ac.Net(), x_prev).transpose();
      const MatrixXd wrong = p.actor_rate * p.dt * ac.LastTdError() * ac.Noise() * Act(ac.Net(), x).transpose();
      ASSERT_LT((dwa - right).cwiseAbs().maxCoeff(), 1e-14);
      if (std::abs(ac.LastTdError()) > 1e-3) {
        ASSERT_GT((dwa - wrong).cwiseAbs().maxCoeff(), 1e-6);
      }
    }
    x_prev = x;
    n_prev = ac.Noise();
    r = -(u[0] - 0.3) * (u[0] - 0.3) - (u[1] - 0.3) * (u[1] - 0.3);  // depends only on u_{k−1}
  }
}

// Why the pairing matters: with independent noise each step and a reward that depends only on
// the previous action, δ_k·n_{k−1} has the sign of the gradient while δ_k·n_k averages to ≈ 0.
TEST(ActorCritic, U11OnlyThePreviousNoiseCorrelatesWithTheTdError) {
  Rng rng(41);
  ActorCriticParams p = BanditParams(0.3);
  p.actor_rate = 0;  // A = 0 held, below the optimum 0.461
  ActorCritic ac(p, SingleBasis(), 1, rng);
  VectorXd u;
  double r = 0, n_prev = 0, right = 0, wrong = 0;
  const int steps = 10000;
  ac.BeginEpisode();
  for (int k = 0; k <= steps; ++k) {
    ac.Step(V1(0), r, u);
    if (k > 0) {
      right += ac.LastTdError() * n_prev / steps;
      wrong += ac.LastTdError() * ac.Noise()[0] / steps;
    }
    n_prev = ac.Noise()[0];
    r = -(u[0] - 0.3) * (u[0] - 0.3);
  }
  std::cout << "[U11] mean δ_k n_{k−1} = " << right << ", mean δ_k n_k = " << wrong << "\n";
  EXPECT_GT(right, 0.0);
  EXPECT_LT(std::abs(wrong), 0.1 * right);
}

// ---------------------------------------------------------------------------------------------
// U12 Noise statistics (τ_n = 1, Δt = 0.02, 10⁶ steps).

TEST(ActorCritic, U12NoiseStatistics) {
  for (NoiseMode mode : {NoiseMode::kWhite, NoiseMode::kPerStep}) {
    Rng rng(51);
    ActorCriticParams p;
    p.noise_mode = mode;
    p.noise_tau = 1.0;  // the known answers are at τ_n = 1 s
    p.critic_rate = 0;
    p.actor_rate = 0;
    ActorCritic ac(p, SingleBasis(), 1, rng);
    const int steps = 1000000, burn = 1000, lags[] = {1, 10, 50};
    std::vector<double> n(steps);
    VectorXd u;
    const VectorXd x = V1(0);
    ac.BeginEpisode();
    for (int k = 0; k < burn + steps; ++k) {
      ac.Step(x, 0, u);
      if (k >= burn) n[k - burn] = ac.Noise()[0];
    }
    double mean = 0;
    for (double v : n) mean += v / steps;
    double var = 0;
    for (double v : n) var += (v - mean) * (v - mean) / steps;
    const double sd = std::sqrt(var), expect = mode == NoiseMode::kWhite ? 0.7107 : 0.1005;
    std::cout << "[U12] " << (mode == NoiseMode::kWhite ? "white" : "per-step") << ": sd = " << sd << " (expect "
              << expect << "), mean = " << mean;
    EXPECT_NEAR(sd, expect, 0.02 * expect);
    EXPECT_LT(std::abs(mean), 0.1 * expect);
    for (int lag : lags) {
      double c = 0;
      for (int k = 0; k + lag < steps; ++k) c += (n[k] - mean) * (n[k + lag] - mean);
      const double rho = c / (steps - lag) / var;
      std::cout << ", lag " << lag << ": " << rho << " (" << std::pow(0.98, lag) << ")";
      EXPECT_NEAR(rho, std::pow(0.98, lag), 0.02);
    }
    std::cout << "\n";
  }
}

// The fixed-amplitude form ("unit"): stationary sd 1 and lag-k autocorrelation (1 − a)^k at every
// τ_n, so τ_n sets the correlation time alone; at τ_n = Δt it is the per-step form, number for
// number (a fresh N(0, 1) each step).
TEST(ActorCritic, UnitNoiseHasSdOneAtEveryCorrelationTime) {
  for (double tau : {0.02, 0.1, 1.0}) {
    Rng rng(52);
    ActorCriticParams p;
    p.noise_mode = NoiseMode::kUnit;
    p.noise_tau = tau;
    p.critic_rate = 0;
    p.actor_rate = 0;
    ActorCritic ac(p, SingleBasis(), 1, rng);
    const int steps = 400000, burn = 1000;
    std::vector<double> n(steps);
    VectorXd u;
    ac.BeginEpisode();
    for (int k = 0; k < burn + steps; ++k) {
      ac.Step(V1(0), 0, u);
      if (k >= burn) n[k - burn] = ac.Noise()[0];
    }
    double mean = 0, var = 0;
    for (double v : n) mean += v / steps;
    for (double v : n) var += (v - mean) * (v - mean) / steps;
    const double a = p.dt / tau;
    // The sd's sampling error grows with the correlation time (4·10⁵ steps are 8000
    // correlation times at τ_n = 1): 5 % there, 2 % below.
    EXPECT_NEAR(std::sqrt(var), 1.0, tau >= 1 ? 0.05 : 0.02) << "tau_n " << tau;
    for (int lag : {1, 10}) {
      double c = 0;
      for (int k = 0; k + lag < steps; ++k) c += (n[k] - mean) * (n[k + lag] - mean);
      EXPECT_NEAR(c / (steps - lag) / var, std::pow(1 - a, lag), 0.02) << "tau_n " << tau << " lag " << lag;
    }
  }
  ActorCriticParams p;
  p.noise_tau = p.dt;
  p.noise_mode = NoiseMode::kUnit;
  ActorCriticParams q = p;
  q.noise_mode = NoiseMode::kPerStep;
  Rng ra(53), rb(53);
  ActorCritic a(p, PendulumNet(), 1, ra), b(q, PendulumNet(), 1, rb);
  a.BeginEpisode();
  b.BeginEpisode();
  VectorXd ua, ub;
  for (int k = 0; k < 200; ++k) {
    a.Step(V2(0.01 * k, 0), 0.1, ua);
    b.Step(V2(0.01 * k, 0), 0.1, ub);
    ASSERT_EQ(ua[0], ub[0]) << k;
  }
}

// ---------------------------------------------------------------------------------------------
// Episodes, EndEpisode, initial weights, determinism, validation.

TEST(ActorCritic, BeginEpisodeResetsTraceNoiseAndPairingButKeepsWeights) {
  Rng rng(61);
  ActorCriticParams p;
  p.noise_mode = NoiseMode::kWhite;  // a gain other than 1, so that the check below sees it
  p.noise_tau = 1.0;
  ActorCritic ac(p, PendulumNet(), 1, rng);
  Pendulum plant;
  VectorXd u;
  ac.BeginEpisode();
  for (int k = 0; k < 200; ++k) {
    ac.Step(plant.State(), plant.Reward(), u);
    plant.Advance(u[0]);
  }
  ASSERT_GT(ac.CriticWeights().cwiseAbs().maxCoeff(), 0.0);
  ASSERT_GT(ac.Trace().cwiseAbs().maxCoeff(), 0.0);
  const VectorXd w = ac.CriticWeights();
  const MatrixXd wa = ac.ActorWeights();
  ac.BeginEpisode();
  EXPECT_EQ(ac.Trace().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(ac.Noise().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(ac.CriticWeights(), w);
  // The first step of the new episode makes no update, whatever the reward, and its noise
  // starts from 0: n_0 = (√Δt/τ_n)·ξ.
  Rng replay = rng;
  ac.Step(plant.State(), 1e3, u);
  EXPECT_EQ(ac.LastTdError(), 0.0);
  EXPECT_EQ(ac.CriticWeights(), w);
  EXPECT_EQ(ac.ActorWeights(), wa);
  EXPECT_EQ(ac.Noise()[0], std::sqrt(p.dt) / p.noise_tau * replay.Normal());
}

TEST(ActorCritic, EndEpisodeMakesTheLastUpdateWithThePreviousNoiseAndDrawsNothing) {
  Rng rng(71);
  ActorCriticParams p;
  ActorCritic ac(p, PendulumNet(), 1, rng);
  Pendulum plant;
  VectorXd u, x_prev;
  ac.BeginEpisode();
  for (int k = 0; k < 100; ++k) {
    x_prev = plant.State();
    ac.Step(x_prev, plant.Reward(), u);
    plant.Advance(u[0]);
  }
  const VectorXd x = plant.State(), n = ac.Noise(), b_prev = Act(ac.Net(), x_prev);
  const VectorXd w = ac.CriticWeights(), e = ac.Trace();
  const MatrixXd wa = ac.ActorWeights();
  const double v = ac.Value(x), v_prev = w.dot(b_prev), r = plant.Reward();
  Rng before = rng;
  ac.EndEpisode(x, r);
  const double delta = ActorCritic::TdError(p, r, v_prev, v);
  EXPECT_NEAR(ac.LastTdError(), delta, 1e-12);
  EXPECT_EQ(ac.LastValue(), v);
  const VectorXd e_new = (1 - p.dt / p.kappa) * e + p.dt * b_prev;
  EXPECT_LT((ac.Trace() - e_new).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((ac.CriticWeights() - (w + p.critic_rate * p.dt * delta * e_new)).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT((ac.ActorWeights() - (wa + p.actor_rate * p.dt * delta * n * b_prev.transpose())).cwiseAbs().maxCoeff(),
            1e-13);
  EXPECT_EQ(ac.Noise(), n);
  EXPECT_EQ(rng.Next(), before.Next());  // no random number drawn
  // The pairing ended: a second EndEpisode changes nothing.
  const VectorXd w_end = ac.CriticWeights();
  ac.EndEpisode(x, r);
  EXPECT_EQ(ac.LastTdError(), 0.0);
  EXPECT_EQ(ac.CriticWeights(), w_end);
}

TEST(ActorCritic, InitialWeights) {
  ActorCriticParams p;
  {
    Rng rng(81), fresh(81);
    ActorCritic ac(p, PendulumNet(), 2, rng);  // init_weights = 0: zeros, nothing drawn
    EXPECT_EQ(ac.CriticWeights().cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(ac.ActorWeights().cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(rng.Next(), fresh.Next());
  }
  p.init_weights = 0.01;
  Rng rng(81), replay(81);
  ActorCritic ac(p, PendulumNet(), 2, rng);
  const int K = ac.Net().Size();
  EXPECT_LE(ac.CriticWeights().cwiseAbs().maxCoeff(), 0.01);
  EXPECT_GT(ac.CriticWeights().cwiseAbs().maxCoeff(), 0.009);
  EXPECT_LE(ac.ActorWeights().cwiseAbs().maxCoeff(), 0.01);
  // The documented order: K critic weights, then the actor output by output.
  for (int k = 0; k < K; ++k) ASSERT_EQ(ac.CriticWeights()[k], replay.Uniform(-0.01, 0.01));
  for (int j = 0; j < 2; ++j)
    for (int k = 0; k < K; ++k) ASSERT_EQ(ac.ActorWeights()(j, k), replay.Uniform(-0.01, 0.01));
}

TEST(ActorCritic, SameSeedGivesBitIdenticalWeights) {
  auto run = [](std::uint64_t seed) {
    Rng rng(seed);
    ActorCriticParams p;
    p.init_weights = 0.01;
    ActorCritic ac(p, PendulumNet(), 1, rng);
    VectorXd u;
    for (int episode = 0; episode < 5; ++episode) {
      Pendulum plant;
      plant.theta = rng.Uniform(-kPi, kPi);
      ac.BeginEpisode();
      for (int k = 0; k < 500; ++k) {
        ac.Step(plant.State(), plant.Reward(), u);
        plant.Advance(u[0]);
      }
      ac.EndEpisode(plant.State(), plant.Reward());
    }
    EXPECT_TRUE(ac.Finite());
    return std::make_pair(VectorXd(ac.CriticWeights()), MatrixXd(ac.ActorWeights()));
  };
  const auto a = run(91), b = run(91), c = run(92);
  EXPECT_EQ(a.first, b.first);  // Eigen ==: every element bit-identical
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.first, c.first);
  EXPECT_NE(a.second, c.second);
}

TEST(ActorCritic, RejectsInvalidParameters) {
  Rng rng(1);
  auto make = [&](auto edit, int actions = 1) {
    ActorCriticParams p;
    edit(p);
    ActorCritic ac(p, SingleBasis(), actions, rng);
  };
  EXPECT_NO_THROW(make([](ActorCriticParams&) {}));
  EXPECT_THROW(make([](ActorCriticParams& p) { p.dt = 0; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams& p) { p.kappa = 0.01; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams& p) { p.noise_tau = 0.01; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams& p) { p.v1 = p.v0; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams& p) { p.actor_rate = -1; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams& p) { p.init_weights = -1; }), std::invalid_argument);
  EXPECT_THROW(make([](ActorCriticParams&) {}, 0), std::invalid_argument);
  ActorCritic ac(ActorCriticParams{}, SingleBasis(), 1, rng);
  EXPECT_THROW(ac.SetWeights(VectorXd::Zero(2), MatrixXd::Zero(1, 1)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The Ch. 5 extensions (docs/rl.md "Homeokinesis inside the actor-critic"): an external probe in
// place of the noise (HK-RL), the supervised pre-training step and the propagation rule.

// U15: the propagation rule keeps a visited basis' actor column where the value at its centre is
// at least the threshold and negates it below; unvisited bases keep theirs.
TEST(ActorCritic, U15PropagationBySignOfTheCentreValue) {
  const VectorXd v = (VectorXd(4) << 0.5, -0.2, 0.0, -1.0).finished();
  const std::vector<bool> all(4, true);
  auto run = [&](double threshold, const std::vector<bool>& visited, int& negated) {
    MatrixXd a = (MatrixXd(1, 4) << 1, 2, 3, 4).finished();
    negated = ActorCritic::PropagateBySign(v, visited, threshold, a);
    return std::vector<double>(a.data(), a.data() + 4);
  };
  int n = 0;
  EXPECT_EQ(run(0.0, all, n), (std::vector<double>{1, -2, 3, -4}));
  EXPECT_EQ(n, 2);
  EXPECT_EQ(run(0.25, all, n), (std::vector<double>{1, -2, -3, -4}));
  EXPECT_EQ(n, 3);
  EXPECT_EQ(run(-0.5, all, n), (std::vector<double>{1, 2, 3, -4}));
  EXPECT_EQ(n, 1);
  EXPECT_EQ(run(0.0, {true, false, true, true}, n), (std::vector<double>{1, 2, 3, -4}));
  EXPECT_EQ(n, 1);
  // Every output row of a column flips together.
  MatrixXd two = (MatrixXd(2, 4) << 1, 2, 3, 4, 5, 6, 7, 8).finished();
  ActorCritic::PropagateBySign(v, all, 0.0, two);
  EXPECT_EQ(two, (MatrixXd(2, 4) << 1, -2, 3, -4, 5, -6, 7, -8).finished());
  MatrixXd wrong(1, 3);
  EXPECT_THROW(ActorCritic::PropagateBySign(v, all, 0.0, wrong), std::invalid_argument);
  EXPECT_THROW(ActorCritic::PropagateBySign(v, {true}, 0.0, two), std::invalid_argument);
}

// CentreValues is V at each basis centre.
TEST(ActorCritic, CentreValuesAreTheValueAtEachCentre) {
  ActorCriticParams p;
  p.init_weights = 0.3;
  Rng rng(4);
  ActorCritic ac(p, PendulumNet(), 1, rng);
  const VectorXd cv = ac.CentreValues();
  ASSERT_EQ(cv.size(), 225);
  for (int k : {0, 17, 112, 224}) EXPECT_EQ(cv[k], ac.Value(ac.Net().Centre(k)));
}

// StepWithProbe given the very noise Step drew reproduces Step bit for bit (the same pairing of
// δ_k with n_{k−1} and b(x_{k−1})), and draws no random number itself.
TEST(ActorCritic, U19StepWithTheNoiseAsProbeIsStep) {
  ActorCriticParams p;
  p.v0 = -1.0;
  Rng ra(11), rb(99), states(5);
  ActorCritic a(p, PendulumNet(), 2, ra), b(p, PendulumNet(), 2, rb);
  VectorXd x(2), ua, ub;
  for (int ep = 0; ep < 3; ++ep) {
    a.BeginEpisode();
    b.BeginEpisode();
    for (int k = 0; k < 200; ++k) {
      x << states.Uniform(-kPi, kPi), states.Uniform(-6, 6);
      const double r = std::cos(x[0]);
      a.Step(x, r, ua);
      Rng copy = rb;  // b must not touch its generator
      b.StepWithProbe(x, r, a.Noise(), ub);
      ASSERT_EQ(rb.Next(), copy.Next()) << "StepWithProbe drew from the rng";
      ASSERT_EQ(ua, ub) << "episode " << ep << " step " << k;
    }
    x << 0.1, 0.0;
    a.EndEpisode(x, 1.0);
    b.EndEpisode(x, 1.0);
  }
  EXPECT_EQ(a.CriticWeights(), b.CriticWeights());
  EXPECT_EQ(a.ActorWeights(), b.ActorWeights());
  VectorXd short_probe(1);
  EXPECT_THROW(b.StepWithProbe(x, 0.0, short_probe, ub), std::invalid_argument);
}

// U19: with σ₀ = 0 the command is s(A(x)); with A = 0 (zero weights, first step) it is
// s(σ·probe); the actor update is η_A·Δt·δ_k·probe_{k−1}·b(x_{k−1}).
TEST(ActorCritic, U19ProbeWiring) {
  ActorCriticParams p;
  p.v0 = -1.0, p.v1 = 1.0;  // V = 0 ⇒ σ = σ₀/2
  Rng rng(3);
  {
    ActorCritic ac(p, PendulumNet(), 1, rng);
    VectorXd x = (VectorXd(2) << 1.0, 2.0).finished(), probe(1), u;
    probe << 0.8;
    ac.StepWithProbe(x, 0.0, probe, u);
    EXPECT_EQ(u[0], Squash(0.25 * 0.8));
    // The next step: the actor moves by η_A·Δt·δ·probe_0·b(x_0).
    const MatrixXd before = ac.ActorWeights();
    VectorXd b0;
    ac.Net().Activations(x, b0);
    VectorXd x1 = (VectorXd(2) << 1.1, 1.5).finished(), probe1(1);
    probe1 << -0.3;
    ac.StepWithProbe(x1, 0.7, probe1, u);
    const double delta = ac.LastTdError();
    EXPECT_NE(delta, 0.0);
    const MatrixXd expected = before + (p.actor_rate * p.dt * delta * 0.8) * b0.transpose();
    EXPECT_LT((ac.ActorWeights() - expected).cwiseAbs().maxCoeff(), 1e-15);
  }
  {
    p.sigma0 = 0.0;
    p.init_weights = 0.5;
    ActorCritic ac(p, PendulumNet(), 1, rng);
    Rng states(8);
    VectorXd x(2), probe(1), u, a;
    for (int k = 0; k < 50; ++k) {
      x << states.Uniform(-kPi, kPi), states.Uniform(-6, 6);
      probe << states.Uniform(-1, 1);
      ac.StepWithProbe(x, std::cos(x[0]), probe, u);
      ac.Policy(x, a);
      ASSERT_EQ(u[0], Squash(a[0])) << k;
    }
  }
}

// FitStep: the critic learns exactly as under Step (its update does not depend on the action),
// the actor makes no TD update but converges to the target at a state visited again and again
// (LMS on the normalised bases), and no random number is drawn.
TEST(ActorCritic, FitStepLearnsTheCriticAsStepAndFitsTheActorToTheTarget) {
  ActorCriticParams p;
  Rng ra(1), rb(1);
  ActorCritic a(p, PendulumNet(), 1, ra), b(p, PendulumNet(), 1, rb);
  Rng states(2);
  VectorXd x(2), u, target(1);
  for (int k = 0; k < 500; ++k) {
    x << states.Uniform(-kPi, kPi), states.Uniform(-6, 6);
    target << std::sin(x[0]);
    a.Step(x, std::cos(x[0]), u);
    b.FitStep(x, std::cos(x[0]), target, 0.1);
  }
  EXPECT_EQ(a.CriticWeights(), b.CriticWeights());
  EXPECT_EQ(b.LastValue(), a.LastValue());
  EXPECT_EQ(rb.Next(), Rng(1).Next()) << "FitStep drew from the rng";
  // The pure fit at one state: from A = 0 the error shrinks by exactly 1 − rate·‖b(x)‖² per step.
  ActorCritic c(p, PendulumNet(), 2, ra);
  x << 0.4, -1.0;
  VectorXd t2 = (VectorXd(2) << 1.5, -0.7).finished(), pol, bx;
  c.Net().Activations(x, bx);
  const double factor = std::pow(1.0 - 0.1 * bx.squaredNorm(), 400);
  for (int k = 0; k < 400; ++k) c.FitStep(x, 0.0, t2, 0.1);
  c.Policy(x, pol);
  EXPECT_NEAR(pol[0], 1.5 * (1 - factor), 1e-9);
  EXPECT_NEAR(pol[1], -0.7 * (1 - factor), 1e-9);
  for (int k = 0; k < 4000; ++k) c.FitStep(x, 0.0, t2, 0.1);
  c.Policy(x, pol);
  EXPECT_NEAR(pol[0], 1.5, 1e-9);
  // After a FitStep the noise is 0, so the next Step's actor update is nil.
  const MatrixXd before = c.ActorWeights();
  c.Step(x, 1.0, u);
  EXPECT_EQ(c.ActorWeights(), before);
  EXPECT_THROW(c.FitStep(x, 0.0, target, 0.1), std::invalid_argument);
}

// A factored network (docs/rl.md "HK-RL on the hexapod"): each part's bases are its own plain
// network's activations on its own dimensions, side by side, so they sum to the number of parts.
TEST(Ngnet, FactoredIsItsPartsSideBySide) {
  const Ngnet a({{4, -1, 1, false}, {3, -2, 2, false}}), b({{5, -kPi, kPi, true}});
  const Ngnet f = Ngnet::Factored({a, b});
  EXPECT_EQ(f.Parts(), 2);
  EXPECT_EQ(f.Size(), 12 + 5);
  EXPECT_EQ(f.Dimensions(), 3);
  EXPECT_EQ(a.Parts(), 1);
  EXPECT_EQ(f.PartOf(0), 0);
  EXPECT_EQ(f.PartOf(11), 0);
  EXPECT_EQ(f.PartOf(12), 1);
  EXPECT_EQ(f.PartOf(16), 1);
  EXPECT_EQ(a.PartOf(11), 0);
  EXPECT_THROW(f.PartOf(17), std::out_of_range);
  Rng rng(5);
  for (int k = 0; k < 50; ++k) {
    const double x0 = rng.Uniform(-1.5, 1.5), x1 = rng.Uniform(-3, 3), x2 = rng.Uniform(-7, 7);
    VectorXd x(3);
    x << x0, x1, x2;
    const VectorXd bf = Act(f, x), ba = Act(a, V2(x0, x1)), bb = Act(b, V1(x2));
    EXPECT_EQ(bf.head(12), ba);
    EXPECT_EQ(bf.tail(5), bb);
    EXPECT_NEAR(bf.sum(), 2.0, 1e-12);
  }
  EXPECT_THROW(f.Centre(0), std::logic_error);
  EXPECT_THROW(Ngnet::Factored({}), std::invalid_argument);
  EXPECT_THROW(Ngnet::Factored({f, a}), std::invalid_argument);
}

// With a factored network of one part per action, actor j sees only part j: its weights outside
// part j stay 0 through random initial weights, the update, the fit and SetWeights, and inside
// part j its update is the plain rule's row j, η_A·Δt·δ·n_j·b_j(x_{k−1}).
TEST(ActorCritic, FactoredActorKeepsToItsOwnPart) {
  const Ngnet part({{4, -1, 1, false}});
  const Ngnet net = Ngnet::Factored({part, part, part});
  Rng rng(41);
  ActorCriticParams p = BanditParams(0.3);
  p.actor_rate = 1.0;
  p.init_weights = 0.1;
  ActorCritic ac(p, net, 3, rng);
  auto outside_is_zero = [&](const MatrixXd& w) {
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < net.Size(); ++i)
        if (net.PartOf(i) != j && w(j, i) != 0.0) return false;
    return true;
  };
  ASSERT_TRUE(outside_is_zero(ac.ActorWeights()));
  EXPECT_GT(ac.ActorWeights().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(ActorCritic(p, net, 2, rng), std::invalid_argument);
  Rng states(42);
  VectorXd u, x_prev, n_prev;
  double r = 0;
  ac.BeginEpisode();
  for (int k = 0; k < 300; ++k) {
    VectorXd x(3);
    for (int d = 0; d < 3; ++d) x[d] = states.Uniform(-1, 1);
    const MatrixXd wa = ac.ActorWeights();
    ac.Step(x, r, u);
    ASSERT_TRUE(outside_is_zero(ac.ActorWeights())) << k;
    if (k > 0) {
      const MatrixXd full = p.actor_rate * p.dt * ac.LastTdError() * n_prev * Act(net, x_prev).transpose();
      const MatrixXd dwa = ac.ActorWeights() - wa;
      for (int j = 0; j < 3; ++j)
        for (int i = 0; i < net.Size(); ++i) ASSERT_NEAR(dwa(j, i), net.PartOf(i) == j ? full(j, i) : 0.0, 1e-14) << k;
    }
    x_prev = x;
    n_prev = ac.Noise();
    r = -u.squaredNorm();
  }
  ac.FitStep(x_prev, r, VectorXd::Constant(3, 0.5), 0.1);
  EXPECT_TRUE(outside_is_zero(ac.ActorWeights()));
  ac.SetWeights(ac.CriticWeights(), MatrixXd::Ones(3, net.Size()));
  EXPECT_TRUE(outside_is_zero(ac.ActorWeights()));
  EXPECT_EQ(ac.ActorWeights().sum(), net.Size());
  // Each action is its own part's policy: A_j(x) = w_j · b_j(x_j).
  VectorXd x(3), a;
  x << 0.2, -0.4, 0.9;
  ac.Policy(x, a);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(a[j], 1.0, 1e-12);  // the bases of each part sum to 1
}
