// The rover on its terrain (docs/robots.md, thesis Ch. 4): rest, traversability at every difficulty,
// determinism.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>

#include "homeo/core/rng.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/rover.h"

using namespace homeo;
using namespace homeo::robots;

namespace {
Eigen::VectorXd Pose(const RoverWorld& w) {
  Eigen::VectorXd s(9);
  w.State(s);
  return s;
}
}  // namespace

// Zero motor commands (the velocity motors hold the wheels): the rover settles and stays still
// for 60 simulated seconds, on flat ground and at α = 1 at its default start (a crossing of the
// flat channels), with no NaN and no explosion. Tolerance: 1 cm.
TEST(Rover, RestsStillOnFlatGroundAndOnTheSteepestTerrain) {
  PrepareThreadForPhysics();
  for (double alpha : {0.0, 1.0}) {
    RoverParams p;
    p.terrain.difficulty = alpha;
    Rng rng(1);
    RoverWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
    for (int i = 0; i < 200; ++i) w.Act(y);  // settle for 2 s
    const Eigen::VectorXd start = Pose(w);
    for (int i = 0; i < 6000; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
    }
    const Eigen::VectorXd end = Pose(w);
    const double drift = std::hypot(end[0] - start[0], end[1] - start[1]);
    std::cout << "alpha " << alpha << ": planar drift over 60 s " << drift << " m\n";
    EXPECT_LT(drift, 0.01) << "alpha " << alpha;
    EXPECT_LT(std::abs(end[2] - start[2]), 0.01);
    EXPECT_TRUE(end.allFinite());
  }
}

// Parked on a bump's slope at α = 1 the held wheels creep downhill: docs/robots.md's contact slip is
// force-dependent (0.01 m/s per N). The rover stays upright and finite; the creep is reported.
TEST(Rover, ParkedOnASlopeCreepsSlowlyAndStaysUpright) {
  PrepareThreadForPhysics();
  RoverParams p;
  p.terrain.difficulty = 1.0;
  p.x0 = 1.3;
  p.y0 = 0.4;
  Rng rng(1);
  RoverWorld w(p, rng);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
  for (int i = 0; i < 200; ++i) w.Act(y);
  const Eigen::VectorXd start = Pose(w);
  for (int i = 0; i < 6000; ++i) {
    w.Act(y);
    ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
  }
  const Eigen::VectorXd end = Pose(w);
  const double drift = std::hypot(end[0] - start[0], end[1] - start[1]);
  std::cout << "slope creep over 60 s: " << drift << " m\n";
  EXPECT_LT(drift, 1.0);
  EXPECT_GT(std::abs(end[3]), 0.9);  // quaternion w: still nearly level, not tipped over
}

// All wheels forward: the rover crosses the arena along x and along y at α = 0, 0.5 and 1, in a
// flat channel, on a slope and over the bump ridges.
TEST(Rover, CrossesTheArenaAlongXAndYAtEveryDifficulty) {
  PrepareThreadForPhysics();
  for (double alpha : {0.0, 0.5, 1.0}) {
    for (int axis = 0; axis < 2; ++axis) {
      for (double offset : {0.0, 0.5, 1.0}) {
        RoverParams p;
        p.terrain.difficulty = alpha;
        p.x0 = axis == 0 ? -17.0 : offset;
        p.y0 = axis == 0 ? offset : -17.0;
        p.yaw0 = axis == 0 ? 0.0 : 1.5707963267948966;
        Rng rng(2);
        RoverWorld w(p, rng);
        Eigen::VectorXd y = Eigen::VectorXd::Ones(4);
        double t = 0;
        for (; t < 120.0; t += kControlPeriod) {
          w.Act(y);
          ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
          if (Pose(w)[axis] > 17.0) break;
        }
        const Eigen::VectorXd s = Pose(w);
        std::cout << "alpha " << alpha << " along "
                  << "xy"[axis] << " at offset " << offset << ": reached " << s[axis] << " m in " << t
                  << " s, sideways " << s[1 - axis] - offset << " m\n";
        EXPECT_GT(s[axis], 17.0) << "alpha " << alpha << " axis " << axis << " offset " << offset;
        EXPECT_LT(std::abs(s[1 - axis] - offset), 10.0);  // never pushed into a side wall
      }
    }
  }
}

TEST(Rover, SensorsAreWheelRatesOverMaxRate) {
  PrepareThreadForPhysics();
  RoverParams p;
  p.sensor_noise = 0.0;
  Rng rng(3);
  RoverWorld w(p, rng);
  Eigen::VectorXd y(4), x(4);
  y << 0.5, 0.5, 0.5, 0.5;
  for (int i = 0; i < 300; ++i) w.Act(y);
  w.Sense(x);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(x[i], 0.5, 0.02);  // velocity motors reach their target
}

TEST(Rover, SameSeedSameTrajectory) {
  PrepareThreadForPhysics();
  RoverParams p;
  p.terrain.difficulty = 0.7;
  p.sensor_noise = 0.05;
  auto run = [&] {
    Rng rng(4);
    RoverWorld w(p, rng);
    Eigen::VectorXd y(4), x(4);
    for (int i = 0; i < 2000; ++i) {
      w.Sense(x);
      y << std::sin(i * 0.01), std::cos(i * 0.013), x[0], -x[1];
      w.Act(y);
    }
    return Pose(w);
  };
  const Eigen::VectorXd a = run(), b = run();
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), sizeof(double) * 9));
}

// A rover started on its back ends its trial as "upside down" after exactly kUpsideDownSteps
// control steps when end_upside_down is set, and never otherwise; an upright rover never ends.
TEST(Rover, OnItsBackEndsTheTrialAfterOneSecondWhenAsked) {
  PrepareThreadForPhysics();
  for (bool end : {true, false}) {
    RoverParams p;
    p.roll0 = 3.141592653589793;
    p.end_upside_down = end;
    Rng rng(1);
    RoverWorld w(p, rng);
    Eigen::VectorXd y = Eigen::VectorXd::Constant(4, 0.5);  // spinning wheels do not turn it over
    int ended_at = -1;
    for (int i = 0; i < 300 && ended_at < 0; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
      if (w.Ended()) ended_at = i + 1;
    }
    if (end) {
      EXPECT_EQ(ended_at, RoverWorld::kUpsideDownSteps);
      EXPECT_EQ(*w.Ended(), "upside down");
    } else {
      EXPECT_EQ(ended_at, -1);
    }
    EXPECT_LT(Pose(w)[2], 0.3) << "it fell onto its back";
  }
  RoverParams p;
  p.end_upside_down = true;
  Rng rng(1);
  RoverWorld w(p, rng);
  Eigen::VectorXd y = Eigen::VectorXd::Constant(4, 0.8);
  for (int i = 0; i < 1000; ++i) {
    w.Act(y);
    ASSERT_FALSE(w.Ended().has_value()) << "step " << i;
  }
}
