// The box terrain (terrain.kind = "boxes", docs/robots.md#arena-and-terrain): the thesis's
// experiment set-up, a 20 m walled playground with a lattice of 1 m × 1 m boxes on a 3 m pitch,
// α m high. Its height function, the rover at rest beside the boxes, a scripted drive through the
// channels that enters every 2 m coverage cell, a box that blocks the way, determinism, and the
// other arena robots on it.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/rover.h"
#include "homeo/robots/sphere.h"

using namespace homeo;
using namespace homeo::robots;

namespace {

/// The thesis's playground (20 m, walls 0.208 m thick and 1.5 m high) with boxes of the defaults
/// (1 m footprint, 3 m pitch, α m high), on homeo's plastic ground (see
/// RubberGroundLetsTheRoverSink for the thesis's rubber(5)).
TerrainParams Playground(double alpha) {
  TerrainParams t;
  t.kind = "boxes";
  t.difficulty = alpha;
  t.arena_size = 20.0;
  t.wall_thickness = 0.208;
  t.wall_height = 1.5;
  return t;
}

RoverParams RoverOn(const TerrainParams& t) {
  RoverParams p;
  p.terrain = t;
  p.sensor_noise = 0.0;
  return p;
}

Eigen::VectorXd Pose(const RoverWorld& w) {
  Eigen::VectorXd s(9);
  w.State(s);
  return s;
}

double Yaw(const Eigen::VectorXd& s) {
  const double qw = s[3], qx = s[4], qy = s[5], qz = s[6];
  return std::atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz));
}

double Wrap(double a) { return std::remainder(a, 2 * std::numbers::pi); }

/// Test-only feedback steering along a polyline (pure pursuit on the true pose, skid steering):
/// drives to each waypoint in turn and calls visit(pose) after every control step. Returns false
/// if the rover stalls (no waypoint reached for 30 s) or the world reports a fault.
template <class Visit>
bool Follow(RoverWorld& w, const std::vector<std::array<double, 2>>& path, Visit visit) {
  Eigen::VectorXd y(4);
  std::size_t next = 1;
  int since = 0;
  while (next < path.size()) {
    const Eigen::VectorXd s = Pose(w);
    const auto& a = path[next - 1];
    const auto& b = path[next];
    if (std::hypot(b[0] - s[0], b[1] - s[1]) < 0.3) {
      ++next;
      since = 0;
      continue;
    }
    // Look 0.8 m ahead of the pose's projection on the segment a→b.
    const double sx = b[0] - a[0], sy = b[1] - a[1], len = std::hypot(sx, sy);
    const double along = std::clamp(((s[0] - a[0]) * sx + (s[1] - a[1]) * sy) / len + 0.8, 0.0, len);
    const double tx = a[0] + sx * along / len, ty = a[1] + sy * along / len;
    const double e = Wrap(std::atan2(ty - s[1], tx - s[0]) - Yaw(s));
    const double v = std::abs(e) > 0.5 ? 0.0 : 0.5;  // turn on the spot first when far off heading
    const double turn = std::clamp(1.2 * e, -0.5, 0.5);
    const double left = std::clamp(v - turn, -1.0, 1.0), right = std::clamp(v + turn, -1.0, 1.0);
    y << left, right, left, right;
    w.Act(y);
    if (w.Check()) return false;
    visit(Pose(w));
    if (++since > 3000) return false;
  }
  return true;
}

}  // namespace

// Height: α·box_height on a box's footprint (edges included), 0 in the channels, nothing at
// α = 0, and no box that would cross a wall.
TEST(Terrain, BoxHeightIsTheDifficultyOnABoxAndZeroElsewhere) {
  for (double alpha : {0.0, 0.5, 1.0}) {
    const TerrainParams t = Playground(alpha);
    EXPECT_EQ(TerrainHeight(t, 1.5, 1.5), alpha) << alpha;   // box centre
    EXPECT_EQ(TerrainHeight(t, 1.0, 2.0), alpha) << alpha;   // box corner
    EXPECT_EQ(TerrainHeight(t, -7.5, 4.5), alpha) << alpha;  // a box near the wall
    EXPECT_EQ(TerrainHeight(t, 0.0, 0.0), 0.0);              // channel crossing at the centre
    EXPECT_EQ(TerrainHeight(t, 0.99, 1.5), 0.0);             // just beside a box
    EXPECT_EQ(TerrainHeight(t, 3.0, 1.5), 0.0);              // channel between two boxes
    EXPECT_EQ(TerrainHeight(t, 9.0, 9.0), 0.0);              // channel along the wall
  }
  TerrainParams t = Playground(1.0);
  t.box_height = 0.4;
  EXPECT_EQ(TerrainHeight(t, 4.5, -4.5), 0.4);
  // Lattice through the centre: boxes at 0, ±3, ±6, ±9; at ±9 (8.5…9.5) only while the walls
  // (at ±arena_size/2) leave room for the whole box.
  t.box_offset = 0.0;
  t.arena_size = 19.0;
  EXPECT_EQ(TerrainHeight(t, 0.0, 0.0), 0.4);
  EXPECT_EQ(TerrainHeight(t, 9.0, 0.0), 0.4);
  t.arena_size = 18.9;
  EXPECT_EQ(TerrainHeight(t, 9.0, 0.0), 0.0);
  EXPECT_EQ(TerrainHeight(t, 6.0, 0.0), 0.4);
  // The bump terrain is still the default.
  EXPECT_EQ(TerrainParams{}.kind, "bumps");
  EXPECT_FALSE(TerrainParams{}.Boxes());
}

// The reproduction's coverage grid: 10×10 cells of 2 m over the 20 m playground for the rover
// (diameter 1 m), as in the thesis's set-up.
TEST(Terrain, ThePlaygroundHasTenByTenCoverageCells) {
  const RoverParams p = RoverOn(Playground(1.0));
  EXPECT_EQ(RoverWorld::Diameter(p), 1.0);
  EXPECT_EQ(RoverWorld::CoverageCells(p), 10);
}

// Zero motor commands: the rover stays put for 10 s at the centre crossing and parked beside a
// box (its front 0.5 m from the box face), at α = 0, 0.5 and 1. Tolerance 1 cm in the plane and
// in height, and it does not sink into or jump off the ground.
TEST(Terrain, RoverRestsStillInAChannel) {
  PrepareThreadForPhysics();
  for (double alpha : {0.0, 0.5, 1.0}) {
    for (const auto& start : {std::array<double, 2>{0.0, 0.0}, std::array<double, 2>{0.0, 1.5}}) {
      RoverParams p = RoverOn(Playground(alpha));
      p.x0 = start[0];
      p.y0 = start[1];
      Rng rng(1);
      RoverWorld w(p, rng);
      const Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
      for (int i = 0; i < 200; ++i) w.Act(y);  // settle for 2 s
      const Eigen::VectorXd a = Pose(w);
      double jitter = 0;
      for (int i = 0; i < 1000; ++i) {
        w.Act(y);
        ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
        const Eigen::VectorXd s = Pose(w);
        jitter = std::max(jitter, std::hypot(s[0] - a[0], s[1] - a[1]) + std::abs(s[2] - a[2]));
      }
      const Eigen::VectorXd b = Pose(w);
      std::cout << "alpha " << alpha << " at (" << start[0] << ", " << start[1] << "): body height " << b[2]
                << " m, largest excursion over 10 s " << jitter << " m\n";
      EXPECT_LT(jitter, 0.01) << "alpha " << alpha;
      EXPECT_GT(b[2], 0.15) << "alpha " << alpha;  // on its wheels (body centre ≈ 0.3 m)
      EXPECT_LT(b[2], 0.35) << "alpha " << alpha;
      EXPECT_GT(b[3], 0.999) << "alpha " << alpha;  // level
    }
  }
}

// A scripted boustrophedon through the channels: ten rows along x, one per row of coverage cells,
// joined along the channels by the walls (x = ±9). The channels are 2 m wide and centred on
// y = 0, ±3, ±6, ±9; those on a cell boundary (0, ±6) are driven twice, 0.25 m either side of
// their centre line. Every one of the 10×10 cells must be entered by the body centre, at α = 0,
// 0.5 and 1 (at α = 1 between 1 m blocks), without touching the walls.
TEST(Terrain, ScriptedDriveThroughTheChannelsEntersEveryCoverageCell) {
  PrepareThreadForPhysics();
  const std::vector<double> rows = {-9, -6.25, -5.75, -3, -0.25, 0.25, 3, 5.75, 6.25, 9};
  std::vector<std::array<double, 2>> path = {{0, 0}, {-9, 0}, {-9, -9}};
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const double from = r % 2 == 0 ? -9 : 9;
    path.push_back({from, rows[r]});
    path.push_back({-from, rows[r]});
  }
  for (double alpha : {0.0, 0.5, 1.0}) {
    RoverParams p = RoverOn(Playground(alpha));
    Rng rng(2);
    RoverWorld w(p, rng);
    ASSERT_EQ(RoverWorld::CoverageCells(p), 10);
    std::array<std::array<bool, 10>, 10> seen{};
    double worst_clearance = 1e9;  // smallest distance of the body centre from a box's footprint
    int steps = 0;
    const bool done = Follow(w, path, [&](const Eigen::VectorXd& s) {
      ++steps;
      const int i = std::clamp(static_cast<int>(std::floor((s[0] + 10) / 2)), 0, 9);
      const int j = std::clamp(static_cast<int>(std::floor((s[1] + 10) / 2)), 0, 9);
      seen[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = true;
      for (double cx = -7.5; cx <= 7.5; cx += 3)
        for (double cy = -7.5; cy <= 7.5; cy += 3)
          worst_clearance = std::min(worst_clearance, std::hypot(std::max(0.0, std::abs(s[0] - cx) - 0.5),
                                                                 std::max(0.0, std::abs(s[1] - cy) - 0.5)));
    });
    int cells = 0;
    for (const auto& col : seen)
      for (bool c : col) cells += c;
    std::cout << "alpha " << alpha << ": " << cells << " of 100 cells in " << steps * kControlPeriod
              << " s; closest approach of the body centre to a box " << worst_clearance << " m\n";
    EXPECT_TRUE(done) << "alpha " << alpha << ": the drive stalled or faulted";
    EXPECT_EQ(cells, 100) << "alpha " << alpha;
    std::string missing;
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j)
        if (!seen[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)])
          missing += " (" + std::to_string(i) + ", " + std::to_string(j) + ")";
    EXPECT_EQ(missing, "") << "alpha " << alpha << ": cells not entered";
  }
}

// All wheels forward from a channel straight at a box whose face is 1 m ahead (x = 1): at α = 1
// the rover is blocked. Its body centre stays before the face; the capsule's front is 0.5 m ahead
// of the centre, and the impact at about 1.2 m/s presses it up to about 0.14 m into the soft
// plastic contact before it bounces back and keeps pushing at the face. At α = 0 there is no box
// and the same drive goes on.
TEST(Terrain, AOneMetreBoxBlocksTheRover) {
  PrepareThreadForPhysics();
  for (double alpha : {0.0, 1.0}) {
    RoverParams p = RoverOn(Playground(alpha));
    p.x0 = 0.0;
    p.y0 = 1.5;
    Rng rng(3);
    RoverWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Ones(4);
    double xmax = -1e9, xlate = -1e9;
    for (int i = 0; i < 1000; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
      const double x = Pose(w)[0];
      xmax = std::max(xmax, x);
      if (i >= 300) xlate = std::max(xlate, x);
      if (xmax > 5) break;
    }
    std::cout << "alpha " << alpha << ": furthest x " << xmax << " m, after 3 s " << xlate << " m\n";
    if (alpha > 0) {
      EXPECT_LT(xmax, 0.75);  // never past the face by more than half the capsule's radius
      EXPECT_LT(xlate, 0.6);  // pushing against the face
    } else {
      EXPECT_GT(xmax, 5.0);
    }
  }
}

// A start partly on a box is refused (the world throws); wholly on a box's top it starts there.
TEST(Terrain, StartPartlyOnABoxIsAnErrorAndOnTopIsFine) {
  PrepareThreadForPhysics();
  RoverParams p = RoverOn(Playground(1.0));
  p.x0 = 1.0;
  p.y0 = 1.5;
  Rng rng(4);
  EXPECT_THROW(RoverWorld(p, rng), std::invalid_argument);
  p.x0 = 0.6;  // the capsule's front reaches 1.1, over the box face
  EXPECT_THROW(RoverWorld(p, rng), std::invalid_argument);
  p.x0 = 0.4;  // footprint (0.557 m) ends 0.04 m before the face
  EXPECT_NO_THROW(RoverWorld(p, rng));
  SphereParams sp;
  sp.terrain = Playground(0.5);
  sp.x0 = 1.0;  // on the box's edge
  sp.y0 = 1.5;
  EXPECT_THROW(SphereWorld(sp, rng), std::invalid_argument);
  HexapodParams hp;
  hp.terrain = Playground(0.5);
  hp.x0 = 0.5;
  hp.y0 = 1.5;
  EXPECT_THROW(HexapodWorld(hp, rng), std::invalid_argument);
  // Boxes of 3 m on a 5 m pitch: the rover starts on the top of the one at the centre.
  TerrainParams big = Playground(0.5);
  big.box_size = 3.0;
  big.box_pitch = 5.0;
  big.box_offset = 0.0;
  p = RoverOn(big);
  RoverWorld w(p, rng);
  const Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
  for (int i = 0; i < 300; ++i) w.Act(y);
  EXPECT_NEAR(Pose(w)[2], 0.5 + 0.3, 0.05);
  // Boxes as wide as the pitch would close the channels.
  big.box_size = 5.0;
  p = RoverOn(big);
  p.x0 = 2.5;
  EXPECT_THROW(RoverWorld(p, rng), std::invalid_argument);
}

// Same seed, same trajectory on the boxes, bit for bit, on this thread and on two others at
// once (each world has its own step implementation); a noisy wandering drive among the boxes.
TEST(Terrain, SameSeedSameTrajectoryOnTheBoxesOnAnyThread) {
  PrepareThreadForPhysics();
  auto run = [] {
    PrepareThreadForPhysics();
    RoverParams p = RoverOn(Playground(1.0));
    p.sensor_noise = 0.05;
    Rng rng(5);
    RoverWorld w(p, rng);
    Eigen::VectorXd y(4), x(4);
    for (int i = 0; i < 3000; ++i) {
      w.Sense(x);
      y << 0.6 + 0.4 * std::sin(i * 0.01), 0.6 + 0.4 * std::cos(i * 0.013), 0.5 + x[0], 0.5 - x[1];
      w.Act(y);
    }
    return Pose(w);
  };
  const Eigen::VectorXd a = run(), b = run();
  Eigen::VectorXd c, d;
  std::thread t1([&] { c = run(); }), t2([&] { d = run(); });
  t1.join();
  t2.join();
  std::cout << "final pose " << a.transpose() << "\n";
  EXPECT_GT(std::hypot(a[0], a[1]), 2.0);  // it went somewhere
  for (const Eigen::VectorXd* o : std::vector<const Eigen::VectorXd*>{&b, &c, &d})
    EXPECT_EQ(0, std::memcmp(a.data(), o->data(), sizeof(double) * 9));
}

// The ground material key: on the thesis's rubber(5) ground (docs/robots.md#contact-materials:
// kp = 100·k₁k₂/(k₁ + k₂) ≈ 444 N/m against the rover's rubber(40) wheels, against 2000 on
// plastic) the resting rover sits about 5 cm lower, its capsule touching the ground; with
// μ = 3·3 = 9 at the wheels it cannot turn on the spot (the scripted drive stalls at its first
// turn), which is why homeo's playground keeps the plastic ground (docs/robots.md).
TEST(Terrain, RubberGroundLetsTheRoverSink) {
  PrepareThreadForPhysics();
  auto rest_height = [](double hardness) {
    TerrainParams t = Playground(1.0);
    t.ground_hardness = hardness;
    RoverParams p = RoverOn(t);
    Rng rng(8);
    RoverWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
    for (int i = 0; i < 500; ++i) w.Act(y);
    return Pose(w)[2];
  };
  const double plastic = rest_height(0.0), rubber = rest_height(5.0);
  std::cout << "resting body height: plastic ground " << plastic << " m, rubber(5) ground " << rubber << " m\n";
  EXPECT_LT(rubber, plastic - 0.03);
  EXPECT_GT(rubber, 0.2);
}

// The sphere and the hexapod live on the box terrain too: at rest in the centre channel at α = 1
// for 5 s they stay where they are (1 cm), with no fault.
TEST(Terrain, SphereAndHexapodRestOnTheBoxes) {
  PrepareThreadForPhysics();
  {
    SphereParams p;
    p.terrain = Playground(1.0);
    p.sensor_noise = 0.0;
    Rng rng(6);
    SphereWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(3);
    Eigen::VectorXd a(10), b(10);
    for (int i = 0; i < 200; ++i) w.Act(y);
    w.State(a);
    for (int i = 0; i < 500; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
    }
    w.State(b);
    std::cout << "sphere: drift " << std::hypot(b[0] - a[0], b[1] - a[1]) << " m, height " << b[2] << " m\n";
    EXPECT_LT(std::hypot(b[0] - a[0], b[1] - a[1]), 0.01);
    EXPECT_NEAR(b[2], 0.5, 0.02);
  }
  {
    HexapodParams p;
    p.terrain = Playground(1.0);
    p.sensor_noise = 0.0;
    Rng rng(7);
    HexapodWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Zero(12);
    Eigen::VectorXd a(11), b(11);
    for (int i = 0; i < 200; ++i) w.Act(y);
    w.State(a);
    for (int i = 0; i < 500; ++i) {
      w.Act(y);
      ASSERT_FALSE(w.Check().has_value()) << w.Check()->reason;
    }
    w.State(b);
    std::cout << "hexapod: drift " << std::hypot(b[0] - a[0], b[1] - a[1]) << " m, height " << b[2] << " m\n";
    EXPECT_LT(std::hypot(b[0] - a[0], b[1] - a[1]), 0.01);
    EXPECT_GT(b[2], 0.1);
  }
}
