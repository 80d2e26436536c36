// The hexapod (docs/robots.md, thesis Sec 3.2.5): servo law, rest, servo tracking, walking contact,
// determinism.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <numbers>

#include "homeo/core/rng.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/physics.h"

using namespace homeo;
using namespace homeo::robots;

namespace {
Eigen::VectorXd StateOf(const HexapodWorld& w) {
  Eigen::VectorXd s(11);
  w.State(s);
  return s;
}
}  // namespace

// The servo law of docs/robots.md on hand-computed values.
TEST(HexapodServo, FollowsTheServoModel) {
  // Range [−0.9, 0.9]: u = 0.5 → target 0.45; error 0.45 − 0.1 = 0.35.
  ServoCommand c = Servo(0.5, 0.1, -0.9, 0.9, 1.5, 0.05, 10.0, 0.005);
  EXPECT_DOUBLE_EQ(c.velocity, 5.0 * 0.35);
  EXPECT_DOUBLE_EQ(c.max_torque, 1.5 * std::tanh(2 * 0.35 / 1.8 + 0.05));
  // Capped so as not to overshoot in one step: error 0.001 → at most 0.001 / dt = 0.2 rad/s.
  c = Servo(0.0, -0.001, -0.9, 0.9, 1.5, 0.05, 1000.0, 0.005);
  EXPECT_DOUBLE_EQ(c.velocity, 0.2);
  // Commands beyond ±1 saturate at the range ends; at the target the torque is F·tanh(damp).
  c = Servo(3.0, 0.9, -0.9, 0.9, 1.5, 0.05, 10.0, 0.005);
  EXPECT_DOUBLE_EQ(c.velocity, 0.0);
  EXPECT_DOUBLE_EQ(c.max_torque, 1.5 * std::tanh(0.05));
  // Asymmetric range [0, 2]: u = −1 → target 0.
  c = Servo(-1.0, 1.0, 0.0, 2.0, 1.0, 0.0, 4.0, 0.01);
  EXPECT_DOUBLE_EQ(c.velocity, -2.0);
}

// Zero commands (every hip at mid-range) on flat ground and at α = 1: nothing explodes for 60 s,
// the trunk stays upright, off its belly, and does not wander. It sinks, though: the splayed legs
// push their feet outwards, and the contact model's force-dependent slip (docs/robots.md: plastic
// slip 0.01 m/(s·N)) lets the feet creep apart until the trunk settles at about 0.18 m after
// 2 minutes. Stated tolerances for the trunk's horizontal drift: 1 cm on level ground (flat, or a
// channel crossing at α = 1); 15 cm standing on a slope, where the feet creep downhill too.
TEST(Hexapod, RestsStillOnFlatGroundAndOnTheSteepestTerrain) {
  PrepareThreadForPhysics();
  for (double alpha : {0.0, 1.0}) {
    for (double x0 : {0.0, 1.3}) {  // a channel crossing, and a point on a slope
      HexapodParams p;
      p.terrain.difficulty = alpha;
      p.x0 = x0;
      p.y0 = 0.4 * x0;
      Rng rng(1);
      HexapodWorld w(p, rng);
      const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
      for (int i = 0; i < 300; ++i) w.Act(y);
      const Eigen::VectorXd a = StateOf(w);
      for (int i = 0; i < 6000; ++i) {
        w.Act(y);
        ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason << " alpha " << alpha;
      }
      const Eigen::VectorXd b = StateOf(w);
      ASSERT_TRUE(b.allFinite());
      const double drift = std::hypot(b[0] - a[0], b[1] - a[1]);
      std::cout << "alpha " << alpha << " x0 " << x0 << ": trunk height " << b[2] << " m, horizontal drift over 60 s "
                << drift << " m\n";
      const bool level = alpha == 0.0 || x0 == 0.0;
      EXPECT_LT(drift, level ? 0.01 : 0.15) << "alpha " << alpha << " x0 " << x0;
      EXPECT_GT(b[2], 0.15) << "trunk on the ground";
      // Upright: the trunk's up axis stays within 20° of vertical (quaternion w, x, y, z).
      const double qx = b[4], qy = b[5];
      const double up_z = 1 - 2 * (qx * qx + qy * qy);
      EXPECT_GT(up_z, std::cos(20 * std::numbers::pi / 180)) << "alpha " << alpha;
    }
  }
}

// Hanging in the air (no ground contact), every hip angle follows its servo target; under the
// legs' own weight the compliant servo leaves a small error: stated tolerance 0.15 in sensor
// units (≈ 0.14 rad up/down, 0.2 rad front/back; it was 0.08 with homeo's former legs, whose
// thighs pointed 45° down and whose servos kept a torque at the set point, servo_damping 0.05:
// the reference's horizontal legs have a longer lever and its servo torque vanishes there). Standing on the ground, the
// trunk's weight on the same soft servos (torque F·tanh(|2e/range| + damp)) leaves at most 0.25.
TEST(Hexapod, HipAnglesFollowServoTargets) {
  PrepareThreadForPhysics();
  for (bool hang : {true, false}) {
    HexapodParams p;
    p.hang = hang;
    p.sensor_noise = 0.0;
    Rng rng(2);
    HexapodWorld w(p, rng);
    Eigen::VectorXd y(12), x(12);
    for (int i = 0; i < 12; ++i) y[i] = 0.6 * std::sin(1.7 * i + 0.3);
    for (int i = 0; i < 300; ++i) w.Act(y);
    w.Sense(x);
    const double worst = (x - y).cwiseAbs().maxCoeff();
    std::cout << (hang ? "hanging" : "standing") << ": worst hip error " << worst << " (sensor units)\n";
    EXPECT_LT(worst, hang ? 0.15 : 0.25);
  }
}

// Signs, for every leg, hanging at yaw 0: +1 up/down lifts the foot, +1 front/back moves it
// forward (+x).
TEST(Hexapod, PositiveCommandsLiftAndAdvanceEveryFoot) {
  PrepareThreadForPhysics();
  for (int l = 0; l < 6; ++l) {
    for (int axis = 0; axis < 2; ++axis) {
      HexapodParams p;
      p.hang = true;
      p.sensor_noise = 0.0;
      Rng rng(5);
      HexapodWorld w(p, rng);
      Eigen::VectorXd z = Eigen::VectorXd::Zero(12);
      for (int i = 0; i < 100; ++i) w.Act(z);
      const auto rest = w.FootPosition(l);
      z[2 * l + axis] = 1.0;
      for (int i = 0; i < 200; ++i) w.Act(z);
      const auto moved = w.FootPosition(l);
      if (axis == 0)
        EXPECT_GT(moved[2], rest[2] + 0.1) << "leg " << l << " up";
      else
        EXPECT_GT(moved[0], rest[0] + 0.1) << "leg " << l << " forward";
    }
  }
}

// The knees are passive springs held at 0: standing still they bend a little under the load.
TEST(Hexapod, KneesAreSpringsHeldAtZero) {
  PrepareThreadForPhysics();
  HexapodParams p;
  Rng rng(3);
  HexapodWorld w(p, rng);
  const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
  for (int i = 0; i < 500; ++i) w.Act(y);
  for (int l = 0; l < 6; ++l) {
    std::cout << "knee " << l << ": " << w.KneeAngle(l) << " rad\n";
    EXPECT_LT(std::abs(w.KneeAngle(l)), 0.3) << "leg " << l;
  }
}

// A tripod gait scripted as sine waves moves the trunk: legs with ground contact push it.
TEST(Hexapod, ScriptedTripodGaitWalks) {
  PrepareThreadForPhysics();
  HexapodParams p;
  p.sensor_noise = 0.0;
  Rng rng(4);
  HexapodWorld w(p, rng);
  Eigen::VectorXd y(12);
  const Eigen::VectorXd a = StateOf(w);
  double forward = 0.0;
  const int steps = 2000;
  for (int t = 0; t < steps; ++t) {
    const double ph = 2 * std::numbers::pi * 1.0 * t * kControlPeriod;  // 1 Hz
    for (int l = 0; l < 6; ++l) {
      const int side = l % 2, row = l / 2;
      const double g = ((row + side) % 2 == 0) ? 0.0 : std::numbers::pi;  // tripods FL,MR,RL / FR,ML,RR
      y[2 * l] = 0.6 * std::sin(ph + g + std::numbers::pi / 2);           // up while swinging forward
      y[2 * l + 1] = 0.5 * std::sin(ph + g);
    }
    w.Act(y);
    ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
    forward += StateOf(w)[10];
  }
  const Eigen::VectorXd b = StateOf(w);
  const double moved = std::hypot(b[0] - a[0], b[1] - a[1]);
  std::cout << "tripod gait: moved " << moved << " m in 20 s, mean forward speed " << forward / steps << " m/s\n";
  EXPECT_GT(moved, 0.5);
}

// The reference simulator's leg geometry (docs/robots.md "Hexapod"): with every joint at 0 the
// trunk centre stands 0.50 m above the feet; under its own weight on the soft servos and knee
// springs it settles lower but well off its belly (half height 0.0625 m).
TEST(Hexapod, StandsAtTheReferenceHeight) {
  PrepareThreadForPhysics();
  HexapodParams p;
  p.sensor_noise = 0.0;
  Rng rng(6);
  HexapodWorld w(p, rng);
  const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
  const double start = StateOf(w)[2];
  for (int i = 0; i < 500; ++i) w.Act(y);
  const double z = StateOf(w)[2];
  std::cout << "start height " << start << " m, standing height " << z << " m\n";
  EXPECT_NEAR(start, 0.512, 0.005);
  EXPECT_GT(z, 0.35);
  EXPECT_LT(z, 0.5);
}

// Scripted commands: all legs fully down push the trunk up above its standing height; all legs
// fully up lower it onto its belly; all down again lift it off the belly. (homeo's former
// geometry, thighs 45° down and V = 10, pushed to 0.42 m at most from the belly.)
TEST(Hexapod, AllLegsDownLiftTheTrunkOffItsBelly) {
  PrepareThreadForPhysics();
  HexapodParams p;
  p.sensor_noise = 0.0;
  Rng rng(7);
  HexapodWorld w(p, rng);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
  auto hold = [&](double updown, int steps) {
    for (int i = 0; i < 12; i += 2) y[i] = updown;
    for (int i = 0; i < steps; ++i) {
      w.Act(y);
      EXPECT_FALSE(w.Check().has_value());
    }
    return StateOf(w)[2];
  };
  const double rest = hold(0.0, 300);
  const double pushed = hold(-1.0, 300);
  const double belly = hold(1.0, 300);
  const double risen = hold(-1.0, 300);
  std::cout << "rest " << rest << " m, all down " << pushed << " m, all up " << belly << " m, down again " << risen
            << " m\n";
  EXPECT_GT(pushed, rest + 0.08);
  EXPECT_LT(belly, 0.12) << "all legs up: the trunk should lie on its belly";
  EXPECT_GT(risen, 0.45) << "all legs down: the trunk should rise off its belly";
}

// Dropped upside down (roll0 = π) with zero commands: the upright operator (the reference
// simulator's demo keeps its robot from falling over) turns the trunk back onto its feet within
// 10 s; switched off, the trunk stays on its back.
TEST(Hexapod, UprightOperatorTurnsAnUpsideDownTrunkOver) {
  PrepareThreadForPhysics();
  for (double torque : {30.0, 0.0}) {
    HexapodParams p;
    p.sensor_noise = 0.0;
    p.roll0 = std::numbers::pi;
    p.upright_torque = torque;
    Rng rng(8);
    HexapodWorld w(p, rng);
    const double up0 = 1 - 2 * (StateOf(w)[4] * StateOf(w)[4] + StateOf(w)[5] * StateOf(w)[5]);
    EXPECT_LT(up0, -0.99) << "starts upside down";
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
    for (int i = 0; i < 1000; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
    }
    const Eigen::VectorXd b = StateOf(w);
    const double up_z = 1 - 2 * (b[4] * b[4] + b[5] * b[5]);
    std::cout << "upright_torque " << torque << ": up axis z " << up_z << ", trunk height " << b[2] << " m\n";
    if (torque > 0) {
      EXPECT_GT(up_z, 0.9);
      EXPECT_GT(b[2], 0.15);
    } else {
      EXPECT_LT(up_z, -0.9);
    }
  }
}

// Same seed, same trajectory, bit for bit; another seed (sensor noise) differs.
TEST(Hexapod, SameSeedSameTrajectory) {
  PrepareThreadForPhysics();
  auto run = [](std::uint64_t seed) {
    HexapodParams p;
    p.terrain.difficulty = 0.5;
    Rng rng(seed);
    HexapodWorld w(p, rng);
    Eigen::VectorXd x(12), y(12);
    for (int t = 0; t < 500; ++t) {
      w.Sense(x);
      for (int i = 0; i < 12; ++i) y[i] = std::tanh(2.0 * x[(i + 1) % 12] + std::sin(0.05 * t + i));
      w.Act(y);
    }
    return StateOf(w);
  };
  const Eigen::VectorXd a = run(7), b = run(7), c = run(8);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), sizeof(double) * 11));
  EXPECT_NE(0, std::memcmp(a.data(), c.data(), sizeof(double) * 11));
}

// The hanging scaffolding with hang_time: the trunk stays where it hangs until hang_time, then
// drops to the ground and stands; without hang_time it hangs for good.
TEST(Hexapod, HangTimeReleasesTheTrunk) {
  PrepareThreadForPhysics();
  for (double hang_time : {0.0, 1.0}) {
    HexapodParams p;
    p.sensor_noise = 0.0;
    p.hang = true;
    p.hang_time = hang_time;
    Rng rng(7);
    HexapodWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
    const double start = StateOf(w)[2];
    for (int i = 0; i < 90; ++i) w.Act(y);  // 0.9 s: still hanging either way
    EXPECT_NEAR(StateOf(w)[2], start, 1e-3) << "hang_time " << hang_time;
    for (int i = 0; i < 400; ++i) w.Act(y);  // to 4.9 s
    const double z = StateOf(w)[2];
    std::cout << "hang_time " << hang_time << ": start " << start << " m, at 4.9 s " << z << " m\n";
    if (hang_time == 0.0) {
      EXPECT_NEAR(z, start, 1e-3);
    } else {
      EXPECT_LT(z, start - 0.2);  // it dropped the 0.3 m it hung above its standing height
      EXPECT_GT(z, 0.35);         // and stands on its legs
    }
  }
}

// sense_rates: 12 more sensors, each hip axis' rate / rate_scale, in the angles' order; they
// agree with the angle sensors' change over a control step while the legs swing (hanging; after
// the first half second, whose jump to the first targets is too fast for a one-step difference).
TEST(Hexapod, RateSensorsFollowTheAnglesChange) {
  PrepareThreadForPhysics();
  HexapodParams p;
  p.hang = true;
  p.sensor_noise = 0.0;
  p.sense_rates = true;
  Rng rng(4);
  HexapodWorld w(p, rng);
  ASSERT_EQ(w.SensorCount(), 24);
  ASSERT_EQ(w.MotorCount(), 12);
  EXPECT_EQ(w.SensorNames()[12], "front_left_updown_rate");
  EXPECT_EQ(w.MotorNames().size(), 12u);
  Eigen::VectorXd y(12), a(24), b(24);
  double err2 = 0, rate2 = 0;
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 12; ++j) y[j] = 0.8 * std::sin(0.05 * i + 0.5 * j);
    w.Sense(a);
    w.Act(y);
    w.Sense(b);
    if (i < 50) continue;
    for (int j = 0; j < 12; ++j) {
      const double limit = j % 2 == 0 ? p.updown_limit : p.frontback_limit;
      const double fd = (b[j] - a[j]) * limit / kControlPeriod;  // rad/s over the step
      const double mid = (a[12 + j] + b[12 + j]) / 2 * p.rate_scale;
      err2 += (fd - mid) * (fd - mid);
      rate2 += fd * fd;
    }
  }
  std::cout << "rms rate " << std::sqrt(rate2 / 1800) << " rad/s, rms mismatch " << std::sqrt(err2 / 1800) << "\n";
  EXPECT_GT(rate2 / 1800, 0.5 * 0.5);
  EXPECT_LT(err2, 0.05 * 0.05 * rate2);
}
