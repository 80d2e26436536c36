// The default terrain ("bumps", docs/robots.md#arena-and-terrain) must not change when other
// terrains are added: open-loop runs of the rover, the sphere and the hexapod on the default arena
// end in poses pinned bit for bit (hexadecimal floats recorded before the box terrain existed).
// Sensor noise is off and Sense() is not called, so only the physics and the terrain decide the
// numbers.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/rover.h"
#include "homeo/robots/sphere.h"

using namespace homeo;
using namespace homeo::robots;

namespace {

std::vector<std::string> Hex(const World& w, int size) {
  Eigen::VectorXd s(size);
  w.State(s);
  std::vector<std::string> out;
  for (int i = 0; i < size; ++i) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%a", s[i]);
    out.emplace_back(buf);
  }
  return out;
}

void ExpectPinned(const std::vector<std::string>& got, const std::vector<std::string>& want, const char* what) {
  std::cout << what << ":";
  for (const auto& g : got) std::cout << " \"" << g << "\",";
  std::cout << "\n";
  EXPECT_EQ(got, want) << what;
}

}  // namespace

// The rover on bumps at α = 0.7, wheels driven by slow sines for 30 s, and driven into the +x
// wall for 6 s (the walls' geometry counts too).
TEST(TerrainGolden, RoverOnTheDefaultBumpsIsUnchanged) {
  PrepareThreadForPhysics();
  {
    RoverParams p;
    p.terrain.difficulty = 0.7;
    p.sensor_noise = 0.0;
    Rng rng(1);
    RoverWorld w(p, rng);
    Eigen::VectorXd y(4);
    for (int i = 0; i < 3000; ++i) {
      y << std::sin(i * 0.01), std::cos(i * 0.013), std::sin(i * 0.007 + 1), std::cos(i * 0.011);
      w.Act(y);
    }
    ExpectPinned(Hex(w, 9),
                 {"0x1.7c212fc42d68ap+1", "-0x1.5201cf35db4a7p+2", "0x1.733773df7feaap-2", "0x1.aeebd14405945p-1",
                  "0x1.a52ec994a80bdp-5", "0x1.d2a0c9e65c023p-6", "-0x1.12daec7846217p-1", "0x1.f4227a6eadf35p-4",
                  "-0x1.21aa73028abacp-2"},
                 "rover sines");
  }
  {
    RoverParams p;
    p.terrain.difficulty = 0.7;
    p.sensor_noise = 0.0;
    p.x0 = 18.0;
    Rng rng(1);
    RoverWorld w(p, rng);
    const Eigen::VectorXd y = Eigen::VectorXd::Ones(4);
    for (int i = 0; i < 600; ++i) w.Act(y);
    ExpectPinned(Hex(w, 9),
                 {"0x1.389f32a6cd15bp+4", "-0x1.5a91ee26a571fp-5", "0x1.3399121aa517fp-2", "0x1.ffed0906dd12ap-1",
                  "-0x1.052dacc133bf1p-8", "0x1.49b4d11e6e3fdp-7", "-0x1.ae0ab7edbe313p-7", "-0x1.a1b2570457334p-9",
                  "-0x1.9ec8937b7001ep-10"},
                 "rover into the wall");
  }
}

TEST(TerrainGolden, SphereOnTheDefaultBumpsIsUnchanged) {
  PrepareThreadForPhysics();
  SphereParams p;
  p.terrain.difficulty = 0.7;
  p.sensor_noise = 0.0;
  Rng rng(1);
  SphereWorld w(p, rng);
  Eigen::VectorXd y(3);
  for (int i = 0; i < 3000; ++i) {
    y << std::sin(i * 0.01), std::cos(i * 0.013), std::sin(i * 0.007 + 1);
    w.Act(y);
  }
  ExpectPinned(Hex(w, 10),
               // Re-pinned when the sphere took the reference's slider sign and servo PID
               // (docs/robots.md "Sphere"); the terrain is unchanged.
               {"-0x1.7c091f96a7011p-3", "-0x1.3e6b89f833adep+1", "0x1.f60cfd15417e3p-2", "-0x1.9e19e037dcf89p-2",
                "-0x1.839f248e6f09cp-2", "-0x1.a957357e68278p-1", "0x1.c3a19ea8a207cp-5", "0x1.15e81d07412cfp+0",
                "0x1.aae0847a3e0e7p-1", "-0x1.6a95b30e05314p-2"},
               "sphere sines");
}

TEST(TerrainGolden, HexapodOnTheDefaultBumpsIsUnchanged) {
  PrepareThreadForPhysics();
  HexapodParams p;
  p.terrain.difficulty = 0.7;
  p.sensor_noise = 0.0;
  Rng rng(1);
  HexapodWorld w(p, rng);
  Eigen::VectorXd y(12);
  for (int t = 0; t < 400; ++t) {
    for (int i = 0; i < 12; ++i) y[i] = std::sin(0.05 * t + i);
    w.Act(y);
  }
  // Re-pinned when the hexapod took the reference simulator's geometry, servo and masses
  // (docs/robots.md "Hexapod"); the terrain code was unchanged by that.
  ExpectPinned(Hex(w, 11),
               {"0x1.6c132714a1189p-3", "0x1.d454dc9fab235p-3", "0x1.09ba71643b1dep-1", "0x1.55ae13f9325dap-1",
                "0x1.fdf5ca934a15p-11", "-0x1.a35bcc5d162aap-5", "0x1.7c68e5293898cp-1", "0x1.9b9e5d03a1ab6p-3",
                "-0x1.7af4e96dd666cp-1", "0x1.1485de3328e26p-3", "-0x1.83f344e0f8135p-1"},
               "hexapod sines");
}
