// robot.kind = "rover": the four-wheeled rover of thesis Ch. 4 in the bumpy arena.

#include "homeo/kinds/registry.h"
#include "homeo/robots/rover.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

using Rover = ArenaRobotConfig<robots::RoverParams, robots::RoverWorld>;

}  // namespace

RobotKind RoverRobotKind() {
  auto k = MakeKind<RobotKind, Rover>("robot", "rover", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = ArenaPathPlot("rover");
  return k;
}

}  // namespace homeo::engine::kinds
