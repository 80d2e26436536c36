// The wentelteefje (docs/robots.md, thesis Sec 3.2.5.2, Fig 3.8): channel counts, rest, spine
// servos, rotating and servo legs, hanging, determinism, and that its dimensions let it curl up and
// roll and walk (scripted open-loop commands).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <numbers>

#include "homeo/core/rng.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/wentelteefje.h"

using namespace homeo;
using namespace homeo::robots;

namespace {
constexpr int kState = 15;  // pose 7, world/com 7, world/roll 1
Eigen::VectorXd StateOf(const WentelteefjeWorld& w) {
  Eigen::VectorXd s(kState);
  w.State(s);
  return s;
}
// Whole turns of the roll over a run: floor(max − min) of the accumulated roll in turns, as the
// curl_ups metric counts them.
struct RollRange {
  double lo = 0, hi = 0;
  void Add(double roll) {
    lo = std::min(lo, roll);
    hi = std::max(hi, roll);
  }
  double Turns() const { return (hi - lo) / (2 * std::numbers::pi); }
};

// The scripted curl-and-roll of WentelteefjeWorld's dimensions (docs/robots.md "Wentelteefje"):
// for 0.5 s nothing, then every spine pitch servo at `curl` (a ring: 6 × 0.6 × 1.2 rad ≈ 4.3 rad of
// bend; the legs and the head close it), from 3 s a travelling wave of amplitude 0.3 and 0.5 Hz
// running from the neck to the tail on top of it, and from 2 s every rotating leg at `legs`.
Eigen::VectorXd CurlAndRoll(int t, double curl, double legs) {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(18);
  const double time = t * kControlPeriod;
  if (time < 0.5) return y;
  for (int k = 0; k < 6; ++k) {
    double u = curl;
    if (time > 3) u += 0.3 * std::sin(2 * std::numbers::pi * (0.5 * (time - 3) - k / 7.0));
    y[2 * k] = u;
  }
  if (time > 2)
    for (int l = 0; l < 6; ++l) y[12 + l] = legs;
  return y;
}
}  // namespace

TEST(Wentelteefje, ChannelCountsAndNames) {
  PrepareThreadForPhysics();
  WentelteefjeParams p;
  Rng rng(1);
  WentelteefjeWorld w(p, rng);
  EXPECT_EQ(w.SensorCount(), 18);
  EXPECT_EQ(w.MotorCount(), 18);
  ASSERT_EQ(w.SensorNames().size(), 18u);
  EXPECT_EQ(w.SensorNames()[0], "neck_pitch");
  EXPECT_EQ(w.SensorNames()[11], "tail2_yaw");
  EXPECT_EQ(w.SensorNames()[12], "front_left_leg_rate");
  EXPECT_EQ(w.MotorNames()[17], "motor_rear_right_leg");
  int columns = 0;
  for (const auto& g : w.StateGroups()) columns += static_cast<int>(g.columns.size());
  EXPECT_EQ(columns, kState);
  p.legs = "servo";
  WentelteefjeWorld s(p, rng);
  EXPECT_EQ(s.SensorCount(), 24);
  EXPECT_EQ(s.MotorCount(), 24);
  EXPECT_EQ(s.SensorNames()[13], "front_left_lift");
  EXPECT_EQ(s.MotorNames()[23], "servo_rear_right_lift");
}

// Zero commands on flat ground, with either kind of leg: nothing explodes for 60 s, the body
// stands upright on its legs (the spine's middle segment off the ground: radius 0.07 m), and
// neither the centre of mass drifts (stated tolerance 1 cm) nor the body rolls.
TEST(Wentelteefje, RestsStillOnFlatGround) {
  PrepareThreadForPhysics();
  for (const char* legs : {"rotating", "servo"}) {
    WentelteefjeParams p;
    p.legs = legs;
    Rng rng(1);
    WentelteefjeWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(w.MotorCount());
    for (int i = 0; i < 300; ++i) w.Act(y);
    const Eigen::VectorXd a = StateOf(w);
    for (int i = 0; i < 6000; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason << " " << legs;
    }
    const Eigen::VectorXd b = StateOf(w);
    ASSERT_TRUE(b.allFinite());
    const double drift = std::hypot(b[7] - a[7], b[8] - a[8]);
    std::cout << legs << " legs: spine height " << b[2] << " m, centre of mass drift over 60 s " << drift
              << " m, speed " << b[13] << " m/s, roll " << b[14] << " turns\n";
    EXPECT_LT(drift, 0.01) << legs;
    EXPECT_LT(b[13], 1e-3) << legs;
    EXPECT_GT(b[2], 0.15) << legs << ": the body lies on the ground";
    EXPECT_LT(std::abs(b[14]), 0.01) << legs;
    // The pose's frame is the trunk's (forward, left, up): upright and heading +x.
    const double qx = b[4], qy = b[5], qz = b[6], qw = b[3];
    EXPECT_GT(1 - 2 * (qx * qx + qy * qy), 0.999) << legs << ": up axis";
    EXPECT_GT(1 - 2 * (qy * qy + qz * qz), 0.999) << legs << ": forward axis";
    EXPECT_GT(qw, 0.99) << legs;
  }
}

// Every spine axis follows its servo target, hanging and standing; the compliant servo law leaves
// an error under the body's weight: stated tolerance 0.1 in sensor units (0.12 rad of pitch).
TEST(Wentelteefje, SpineJointsFollowServoTargets) {
  PrepareThreadForPhysics();
  for (bool hang : {true, false}) {
    WentelteefjeParams p;
    p.hang = hang;
    p.sensor_noise = 0.0;
    Rng rng(2);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18), x(18);
    for (int k = 0; k < 12; ++k) y[k] = 0.6 * std::sin(1.7 * k + 0.3);
    for (int i = 0; i < 300; ++i) w.Act(y);
    w.Sense(x);
    const double worst = (x.head(12) - y.head(12)).cwiseAbs().maxCoeff();
    std::cout << (hang ? "hanging" : "standing") << ": worst spine error " << worst << " (sensor units)\n";
    EXPECT_LT(worst, 0.1);
  }
}

// Signs, hanging: + pitch bends the back hollow (the neck lifts the head, the trunk–tail joint
// the tail), + yaw bends the body to the left (the neck turns the head, the trunk–tail joint the
// tail to +y).
TEST(Wentelteefje, PositivePitchLiftsHeadAndTail) {
  PrepareThreadForPhysics();
  auto com_after = [](int channel, double u) {
    WentelteefjeParams p;
    p.hang = true;
    p.sensor_noise = 0.0;
    Rng rng(3);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18);
    y[channel] = u;
    for (int i = 0; i < 200; ++i) w.Act(y);
    return StateOf(w);
  };
  const Eigen::VectorXd rest = com_after(0, 0.0);
  EXPECT_GT(com_after(0, 1.0)[9], rest[9] + 0.01) << "neck pitch + lifts the head";
  EXPECT_LT(com_after(0, -1.0)[9], rest[9] - 0.01) << "neck pitch − lowers the head";
  EXPECT_GT(com_after(6, 1.0)[9], rest[9] + 0.01) << "trunk_tail pitch + lifts the tail";
  EXPECT_GT(com_after(1, 1.0)[8], rest[8] + 0.005) << "neck yaw + turns the head left";
  EXPECT_GT(com_after(7, 1.0)[8], rest[8] + 0.005) << "trunk_tail yaw + turns the tail left";
  EXPECT_LT(com_after(7, -1.0)[8], rest[8] - 0.005) << "trunk_tail yaw − turns the tail right";
}

// A rotating leg at constant command turns through full turns at u·leg_speed, hanging (no load)
// and standing (its foot hitting the ground every turn): it reads u on the rate sensor, and its
// wrapped angle passes through every quadrant.
TEST(Wentelteefje, RotatingLegTurnsThroughFullTurns) {
  PrepareThreadForPhysics();
  for (bool hang : {true, false}) {
    WentelteefjeParams p;
    p.hang = hang;
    p.sensor_noise = 0.0;
    Rng rng(4);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18), x(18);
    y[12 + 2] = 0.5;  // middle-left leg
    double turned = 0, previous = w.LegAngle(2);
    double rate_sum = 0;
    for (int i = 0; i < 1000; ++i) {
      w.Act(y);
      const double a = w.LegAngle(2);
      double d = a - previous;
      if (d > std::numbers::pi) d -= 2 * std::numbers::pi;
      if (d < -std::numbers::pi) d += 2 * std::numbers::pi;
      turned += d;
      previous = a;
      w.Sense(x);
      rate_sum += x[12 + 2];
    }
    std::cout << (hang ? "hanging" : "standing") << ": leg turned " << turned / (2 * std::numbers::pi)
              << " turns in 10 s, mean rate sensor " << rate_sum / 1000 << "\n";
    EXPECT_NEAR(turned, 0.5 * p.leg_speed * 10, 0.05 * 0.5 * p.leg_speed * 10);
    EXPECT_NEAR(rate_sum / 1000, 0.5, 0.05);
    w.Sense(x);
    EXPECT_LT(std::abs(x[12 + 3]), 0.01) << "the other legs hold still";
  }
  // The periodic readings: "sin" is the sine of the leg angle, "angle" the wrapped angle / π.
  for (const char* sensor : {"sin", "angle"}) {
    WentelteefjeParams p;
    p.hang = true;
    p.sensor_noise = 0.0;
    p.leg_sensor = sensor;
    Rng rng(4);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18), x(18);
    y[12] = 1.0;
    double lo = 1, hi = -1;
    for (int i = 0; i < 200; ++i) {
      w.Act(y);
      w.Sense(x);
      const double expected = p.leg_sensor == "sin" ? std::sin(w.LegAngle(0)) : w.LegAngle(0) / std::numbers::pi;
      ASSERT_NEAR(x[12], expected, 1e-12);
      lo = std::min(lo, x[12]);
      hi = std::max(hi, x[12]);
    }
    EXPECT_LT(lo, -0.95) << sensor;
    EXPECT_GT(hi, 0.95) << sensor;
  }
}

// Servo legs (legs = "servo"): hanging, each leg's swing and lift follow their targets; stated
// tolerance 0.1 in sensor units.
TEST(Wentelteefje, ServoLegsFollowTheirTargets) {
  PrepareThreadForPhysics();
  WentelteefjeParams p;
  p.legs = "servo";
  p.hang = true;
  p.sensor_noise = 0.0;
  Rng rng(5);
  WentelteefjeWorld w(p, rng);
  Eigen::VectorXd y(24), x(24);
  for (int i = 0; i < 24; ++i) y[i] = 0.6 * std::sin(1.3 * i + 0.7);
  for (int i = 0; i < 300; ++i) w.Act(y);
  w.Sense(x);
  const double worst = (x - y).cwiseAbs().maxCoeff();
  std::cout << "servo legs, hanging: worst error " << worst << " (sensor units)\n";
  EXPECT_LT(worst, 0.1);
}

// The hanging scaffolding: held in the air (the middle trunk segment does not move) while hang is
// on, then, with hang_time 1 s, dropped to the ground, where it stands on its legs; without
// hang_time it hangs for good.
TEST(Wentelteefje, HangTimeReleasesTheBody) {
  PrepareThreadForPhysics();
  for (double hang_time : {0.0, 1.0}) {
    WentelteefjeParams p;
    p.sensor_noise = 0.0;
    p.hang = true;
    p.hang_time = hang_time;
    Rng rng(7);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18);
    for (int k = 0; k < 12; ++k) y[k] = 0.5 * std::sin(k);  // the spine moving in the air
    const double start = StateOf(w)[2];
    for (int i = 0; i < 90; ++i) w.Act(y);  // 0.9 s: still hanging either way
    EXPECT_NEAR(StateOf(w)[2], start, 1e-3) << "hang_time " << hang_time;
    EXPECT_TRUE(w.Hanging());
    y.setZero();
    for (int i = 0; i < 400; ++i) w.Act(y);  // to 4.9 s
    const double z = StateOf(w)[2];
    std::cout << "hang_time " << hang_time << ": start " << start << " m, at 4.9 s " << z << " m\n";
    if (hang_time == 0.0) {
      EXPECT_NEAR(z, start, 1e-3);
      EXPECT_TRUE(w.Hanging());
    } else {
      EXPECT_FALSE(w.Hanging());
      EXPECT_LT(z, start - 0.2);  // it dropped
      EXPECT_GT(z, 0.15);         // and stands on its legs
      EXPECT_FALSE(w.Check().has_value());
    }
  }
}

// Same seed, same sensors and state, bit for bit; another seed (sensor noise) differs.
TEST(Wentelteefje, SameSeedSameTrajectory) {
  PrepareThreadForPhysics();
  auto run = [](std::uint64_t seed) {
    WentelteefjeParams p;
    p.terrain.difficulty = 0.5;
    Rng rng(seed);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd x(18), y(18);
    for (int t = 0; t < 500; ++t) {
      w.Sense(x);
      for (int i = 0; i < 18; ++i) y[i] = std::tanh(2.0 * x[(i + 1) % 18] + std::sin(0.05 * t + i));
      w.Act(y);
    }
    Eigen::VectorXd out(18 + kState);
    w.Sense(x);
    out << x, StateOf(w);
    return out;
  };
  const Eigen::VectorXd a = run(7), b = run(7), c = run(8);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), sizeof(double) * a.size()));
  EXPECT_NE(0, std::memcmp(a.data(), c.data(), sizeof(double) * a.size()));
}

// The dimensions allow the curl-up: the scripted CurlAndRoll sequence bends the body into a ring
// standing on edge (the centre of mass rises from 0.2 m to above 0.3 m) and rolls it through at
// least one full turn about its lateral axis within 20 s, with the legs turning either way. Without
// the travelling wave (only the curl and the legs) the ring shuffles but does not roll a turn; a
// straight body (curl 0) with the same wave and legs does not roll either.
TEST(Wentelteefje, ScriptedCurlRollsAtLeastOneFullTurn) {
  PrepareThreadForPhysics();
  auto run = [](double curl, double legs, bool wave, double* max_height) {
    WentelteefjeParams p;
    p.sensor_noise = 0.0;
    Rng rng(9);
    WentelteefjeWorld w(p, rng);
    RollRange r;
    *max_height = 0;
    for (int t = 0; t < 2000; ++t) {
      Eigen::VectorXd y = CurlAndRoll(t, curl, legs);
      if (!wave && t * kControlPeriod > 3)
        for (int k = 0; k < 6; ++k) y[2 * k] = curl;
      w.Act(y);
      EXPECT_FALSE(w.Check().has_value());
      r.Add(w.Roll());
      *max_height = std::max(*max_height, StateOf(w)[9]);
    }
    return r.Turns();
  };
  double height = 0;
  for (double legs : {0.3, -0.3}) {
    const double turns = run(0.6, legs, true, &height);
    std::cout << "curl 0.6, legs " << legs << ": rolled " << turns << " turns, centre of mass up to " << height
              << " m\n";
    EXPECT_GE(std::floor(turns), 1.0) << "legs " << legs;
    EXPECT_GT(height, 0.3);
  }
  const double no_wave = run(0.6, 0.3, false, &height);
  const double straight = run(0.0, 0.3, true, &height);
  std::cout << "without the wave: " << no_wave << " turns; straight body: " << straight << " turns\n";
  EXPECT_LT(no_wave, 1.0);
  EXPECT_LT(straight, 0.5);
}

// A scripted gait of the rotating legs walks: the tripods (front-left, middle-right, rear-left and
// the others) are first set half a turn apart, then every leg turns at u for 20 s. The centre of
// mass moves along +x (the head's direction) by more than 0.5 m, more along x than sideways.
// Measured, not required: the spine sinks towards the ground whenever the supporting tripod passes
// the horizontal (mean spine height about 0.1 m of 0.22 m standing), so the body partly paddles;
// at u = 1 the legs slip and it goes nowhere in particular, and reversed (u < 0) it turns in a
// circle, its tail dragging ahead.
TEST(Wentelteefje, ScriptedRotatingLegGaitWalks) {
  PrepareThreadForPhysics();
  for (double u : {0.25, 0.5}) {
    WentelteefjeParams p;
    p.sensor_noise = 0.0;
    Rng rng(10);
    WentelteefjeWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(18);
    const int half_turn = static_cast<int>(std::round(std::numbers::pi / p.leg_speed / kControlPeriod));
    for (int t = 0; t < half_turn; ++t) {
      for (int l = 0; l < 6; ++l) y[12 + l] = ((l / 2 + l % 2) % 2 == 1) ? 1.0 : 0.0;
      w.Act(y);
    }
    for (int t = 0; t < 100; ++t) {
      y.setZero();
      w.Act(y);
    }
    const Eigen::VectorXd a = StateOf(w);
    double speed = 0, height = 0;
    for (int t = 0; t < 2000; ++t) {
      for (int l = 0; l < 6; ++l) y[12 + l] = u;
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
      speed += StateOf(w)[13];
      height += StateOf(w)[2];
    }
    const Eigen::VectorXd b = StateOf(w);
    const double dx = b[7] - a[7], dy = b[8] - a[8];
    std::cout << "legs at " << u << ": centre of mass moved " << dx << " m along x, " << dy
              << " m along y in 20 s, mean speed " << speed / 2000 << " m/s, mean spine height " << height / 2000
              << " m\n";
    EXPECT_GT(dx, 0.5) << u;
    EXPECT_GT(dx, std::abs(dy)) << u;
  }
}
