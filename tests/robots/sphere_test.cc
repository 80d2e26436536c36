// The spherical robot with three internal masses (docs/robots.md, thesis Sec 3.3).

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <iostream>

#include "homeo/core/rng.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/sphere.h"

using namespace homeo;
using namespace homeo::robots;

namespace {
Eigen::VectorXd StateOf(const SphereWorld& w) {
  Eigen::VectorXd s(10);
  w.State(s);
  return s;
}
}  // namespace

// Masses held at the centre, on flat ground and at α = 1 (at a channel crossing, the lowest
// point): the sphere stays still for 60 s (tolerance 1 cm), nothing explodes. (With the servo's
// integral gain 100× larger, the integral cancels the masses' sag, the resting sphere becomes
// unstable and rolls 19 m in 64 s; SphereParams::ki.)
TEST(Sphere, RestsStillWithTheMassesCentred) {
  PrepareThreadForPhysics();
  // With the reference's servo the resting sphere is an unstable equilibrium (its integral term
  // cancels the masses' sag: a perturbation grows, see MatchesTheReferenceSimulatorUnderFixedFeedback),
  // so without noise it rests until rounding errors have grown: 20 s here. homeo's former servo
  // (no sag compensation) rests for good: 60 s, also at a channel crossing of the steepest bumps.
  for (bool reference : {true, false}) {
    for (double alpha : {0.0, 1.0}) {
      SphereParams p;
      p.terrain.difficulty = alpha;
      if (!reference) {
        p.reference_pid = false;
        p.ki = 0.005;
      }
      Rng rng(1);
      SphereWorld w(p, rng);
      const Eigen::VectorXd y = Eigen::VectorXd::Zero(3);
      for (int i = 0; i < 200; ++i) w.Act(y);
      const Eigen::VectorXd a = StateOf(w);
      for (int i = 0; i < (reference ? 1800 : 6000); ++i) {
        w.Act(y);
        ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
      }
      const Eigen::VectorXd b = StateOf(w);
      const double drift = std::hypot(b[0] - a[0], b[1] - a[1]);
      std::cout << (reference ? "reference servo" : "former servo") << ", alpha " << alpha
                << ": sphere drift at rest: " << drift << " m\n";
      EXPECT_LT(drift, 0.01) << "alpha " << alpha;
      EXPECT_TRUE(b.allFinite());
    }
  }
}

// Side by side with the reference simulator (LpzRobots' three-mass sphere, run by the project with
// the same fixed feedback y = tanh(C x), no noise, 0.01 s steps; docs/robots.md "Sphere"): where
// the shell centre is after t seconds. The first case is the unstable rest: a command of
// tanh(0.001) on one servo grows into rolling. Tolerance 5 % of the reference's distance.
TEST(Sphere, MatchesTheReferenceSimulatorUnderFixedFeedback) {
  PrepareThreadForPhysics();
  struct Case {
    std::array<double, 9> C;
    double t, ref_x, ref_y;
  };
  const Case cases[] = {
      {{0, 0, 0.001, 0, 0, 0, 0, 0, 0}, 20.0, -11.681, 0.0},
      {{0, 0, 1, 0, 0, 0, 0, 0, 0}, 10.0, -19.207, 0.0},
      {{0, 0, 1, 0, 0, 1, 0, 0, 0}, 10.0, -16.162, -16.162},
      {{1, 0, 1, 0, 1, 0, 0, 0, 1}, 10.0, -15.679, 0.0},
  };
  for (const auto& c : cases) {
    SphereParams p;
    p.sensor_noise = 0.0;
    Rng rng(5);
    SphereWorld w(p, rng);
    Eigen::Matrix3d C;
    for (int i = 0; i < 9; ++i) C(i / 3, i % 3) = c.C[static_cast<std::size_t>(i)];
    Eigen::VectorXd x(3), y(3);
    const int steps = static_cast<int>(std::lround(c.t / kControlPeriod));
    for (int k = 0; k < steps; ++k) {
      w.Sense(x);
      y = (C * x).array().tanh().matrix();
      w.Act(y);
    }
    const Eigen::VectorXd s = StateOf(w);
    const double miss = std::hypot(s[0] - c.ref_x, s[1] - c.ref_y), dist = std::hypot(c.ref_x, c.ref_y);
    std::cout << "C[0..2] " << c.C[0] << " " << c.C[1] << " " << c.C[2] << ", t " << c.t << " s: (" << s[0] << ", "
              << s[1] << "), reference (" << c.ref_x << ", " << c.ref_y << ")\n";
    EXPECT_LT(miss, 0.05 * dist);
  }
}

// The servos follow their targets. The position servo (docs/robots.md: KP = 100, force limited to KP)
// is soft: a mass sags under its own weight by up to m·g/KP ≈ 0.1 m along a vertical axis, so the
// stated tolerance is m·g/KP + 1 cm.
TEST(Sphere, ServosFollowTheirTargets) {
  PrepareThreadForPhysics();
  SphereParams p;
  p.sensor_noise = 0.0;
  Rng rng(2);
  SphereWorld w(p, rng);
  Eigen::VectorXd y(3);
  y << 0.5, -0.5, 0.0;
  for (int i = 0; i < 300; ++i) w.Act(y);
  const double tol = p.mass * 9.81 / p.kp + 0.01;
  for (int i = 0; i < 3; ++i) {
    std::cout << "mass " << i << ": " << w.SliderPosition(i) << " m, target " << y[i] * p.travel * p.diameter << "\n";
    EXPECT_NEAR(w.SliderPosition(i), y[i] * p.travel * p.diameter, tol) << "mass " << i;
  }
}

// Shifting a mass moves the centre of gravity: the shell rolls; moving the masses back and forth
// keeps it rolling about the axis perpendicular to the shift.
TEST(Sphere, ShiftingTheMassesMakesItRoll) {
  PrepareThreadForPhysics();
  SphereParams p;
  p.sensor_noise = 0.0;
  Rng rng(3);
  SphereWorld w(p, rng);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(3), x(3);
  y[0] = 1.0;  // mass 1 to the −x end of its slider
  for (int i = 0; i < 300; ++i) w.Act(y);
  const Eigen::VectorXd s = StateOf(w);
  std::cout << "rolled " << std::hypot(s[0], s[1]) << " m after shifting mass 1\n";
  EXPECT_GT(std::hypot(s[0], s[1]), 0.2);
  // Driving mass 1 and mass 3 in quadrature (a crude gait) rolls it on.
  double travelled = 0;
  Eigen::VectorXd prev = s;
  for (int i = 0; i < 3000; ++i) {
    w.Sense(x);
    y << x[2] * 3.0, 0.0, -x[0] * 3.0;  // push the masses towards the side that is up
    w.Act(y);
    const Eigen::VectorXd now = StateOf(w);
    travelled += std::hypot(now[0] - prev[0], now[1] - prev[1]);
    prev = now;
    ASSERT_FALSE(w.Check().has_value());
  }
  std::cout << "rolled " << travelled << " m in 30 s under sensor feedback\n";
  EXPECT_GT(travelled, 1.0);
}

TEST(Sphere, SensorsAreTheZComponentsOfTheBodyAxes) {
  PrepareThreadForPhysics();
  SphereParams p;
  p.sensor_noise = 0.0;
  Rng rng(4);
  SphereWorld w(p, rng);
  Eigen::VectorXd x(3);
  w.Sense(x);
  EXPECT_NEAR(x[0], 0.0, 1e-12);
  EXPECT_NEAR(x[1], 0.0, 1e-12);
  EXPECT_NEAR(x[2], 1.0, 1e-12);  // body z axis points up at the start
  EXPECT_NEAR(x.norm(), 1.0, 1e-12);
}
