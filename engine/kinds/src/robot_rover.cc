// robot.kind = "rover": the four-wheeled rover of thesis Ch. 4 in the bumpy arena.

#include "homeo/kinds/registry.h"
#include "homeo/robots/rover.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, robots::RoverParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("length", p.length, 0.1, 2, "m", "body capsule length (cylinder part), along x");
  v.Real("radius", p.radius, 0.05, 1, "m", "body capsule radius");
  v.Real("body_mass", p.body_mass, 0.1, 100, "kg", "body mass");
  v.Real("wheel_radius", p.wheel_radius, 0.02, 1, "m", "wheel radius");
  v.Real("wheel_mass", p.wheel_mass, 0.01, 20, "kg", "mass of each wheel");
  v.Real("max_wheel_rate", p.max_wheel_rate, 0.1, 100, "rad/s",
         "wheel rate at motor command ±1; sensors are wheel rates / max_wheel_rate");
  v.Real("max_torque", p.max_torque, 0, 100, "N·m", "torque limit of each wheel motor");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Real("x0", p.x0, -200, 200, "m", "start position x of the body centre");
  v.Real("y0", p.y0, -200, 200, "m", "start position y of the body centre");
  v.Real("yaw0", p.yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: along +x)");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster body fails the trial");
}

using Rover = ArenaRobotConfig<robots::RoverParams, robots::RoverWorld>;

}  // namespace

RobotKind RoverRobotKind() {
  auto k = MakeKind<RobotKind, Rover>("robot", "rover", [](auto& v, auto& p) { Visit(v, p); });
  k.plot = ArenaPathPlot("rover");
  return k;
}

}  // namespace homeo::engine::kinds
