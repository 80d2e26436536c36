// Every ODE object of a world belongs to that world (one owner: the world destroys its bodies,
// joints and geoms, the terrain's too): worlds built and destroyed in any order, stepped or
// never stepped, several alive at once on one thread, leave each other bit for bit alone. Run
// under ASan (or valgrind) it also shows that nothing leaks and nothing is used after it was
// destroyed.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/pendulum.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/rover.h"
#include "homeo/robots/sphere.h"

using namespace homeo;
using namespace homeo::robots;

namespace {

struct Kind {
  std::string name;
  std::function<std::unique_ptr<World>(Rng&)> make;
  int steps;
};

std::vector<Kind> Kinds() {
  RoverParams rover;
  rover.terrain.difficulty = 0.7;
  SphereParams sphere;
  sphere.terrain.difficulty = 0.5;
  HexapodParams hexapod;
  hexapod.terrain.difficulty = 0.5;
  return {
      {"pendulum", [](Rng& r) { return std::make_unique<PendulumWorld>(PendulumParams{}, r); }, 1000},
      {"rover", [=](Rng& r) { return std::make_unique<RoverWorld>(rover, r); }, 1000},
      {"sphere", [=](Rng& r) { return std::make_unique<SphereWorld>(sphere, r); }, 1000},
      {"hexapod", [=](Rng& r) { return std::make_unique<HexapodWorld>(hexapod, r); }, 200},
  };
}

/// One world being driven by sensor-dependent commands, one control step at a time.
struct Driven {
  Rng rng{7};
  std::unique_ptr<World> world;
  Eigen::VectorXd x, y;
  int t = 0;
  explicit Driven(const Kind& k) : world(k.make(rng)), x(world->SensorCount()), y(world->MotorCount()) {}
  void Step() {
    world->Sense(x);
    for (int i = 0; i < y.size(); ++i) y[i] = std::sin(0.013 * t * (i + 1)) + 0.5 * x[i % x.size()];
    world->Act(y);
    ++t;
  }
  std::vector<double> State() const {
    std::size_t n = 0;
    for (const auto& g : world->StateGroups()) n += g.columns.size();
    Eigen::VectorXd s(static_cast<Eigen::Index>(n));
    world->State(s);
    return {s.data(), s.data() + s.size()};
  }
};

std::vector<double> Alone(const Kind& k) {
  Driven d(k);
  for (int i = 0; i < k.steps; ++i) d.Step();
  return d.State();
}

bool Same(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(WorldLifetime, WorldsBuiltAndDestroyedInAnyOrderLeaveEachOtherAlone) {
  PrepareThreadForPhysics();
  for (const Kind& k : Kinds()) {
    SCOPED_TRACE(k.name);
    const std::vector<double> reference = Alone(k);
    EXPECT_FALSE(Same(Driven(k).State(), reference));  // it moved
    // A world that is never stepped, destroyed between the others' creation.
    auto a = std::make_unique<Driven>(k);
    auto never_stepped = std::make_unique<Driven>(k);
    auto b = std::make_unique<Driven>(k);
    never_stepped.reset();
    auto c = std::make_unique<Driven>(k);
    // Interleaved; c is destroyed half-way, while a and b go on.
    for (int i = 0; i < k.steps; ++i) {
      a->Step();
      b->Step();
      if (c) c->Step();
      if (c && i == k.steps / 2) c.reset();
    }
    EXPECT_TRUE(Same(a->State(), reference));
    EXPECT_TRUE(Same(b->State(), reference));
    a.reset();  // the first one built goes first
    EXPECT_TRUE(Same(b->State(), reference));
    b.reset();
    EXPECT_TRUE(Same(Alone(k), reference));  // and the thread is as it was
  }
}

// A world of every kind alive at once on one thread, each stepped and destroyed in turn.
TEST(WorldLifetime, WorldsOfEveryKindSideBySide) {
  PrepareThreadForPhysics();
  const std::vector<Kind> kinds = Kinds();
  std::vector<std::vector<double>> reference;
  for (const Kind& k : kinds) reference.push_back(Alone(k));
  std::vector<std::unique_ptr<Driven>> worlds;
  for (const Kind& k : kinds) worlds.push_back(std::make_unique<Driven>(k));
  for (std::size_t w = 0; w < worlds.size(); ++w) {
    for (int i = 0; i < kinds[w].steps; ++i) worlds[w]->Step();
    EXPECT_TRUE(Same(worlds[w]->State(), reference[w])) << kinds[w].name;
  }
  for (std::size_t w = 0; w < worlds.size(); w += 2) worlds[w].reset();
  worlds.clear();
}
