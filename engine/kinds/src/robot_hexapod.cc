// robot.kind = "hexapod": the 12-DoF six-legged walker (thesis Secs 3.2.5.2, 5.5.2.2).

#include "homeo/kinds/registry.h"
#include "homeo/robots/hexapod.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, robots::HexapodParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("trunk_length", p.trunk_length, 0.2, 5, "m", "trunk box along the forward axis (also the coverage diameter)");
  v.Real("trunk_width", p.trunk_width, 0.05, 5, "m", "trunk box width");
  v.Real("trunk_height", p.trunk_height, 0.02, 2, "m", "trunk box height");
  v.Real("mass", p.mass, 0.05, 100, "kg", "total mass");
  v.Real("trunk_mass_fraction", p.trunk_mass_fraction, 0.1, 0.95, "",
         "share of the mass in the trunk; each leg gets an equal share of the rest, a tenth of it in the tarsus");
  v.Real("leg_length", p.leg_length, 0.1, 3, "m", "thigh + shin, two capsules of half this length");
  v.Real("leg_radius", p.leg_radius, 0.005, 0.2, "m", "leg capsule radius");
  v.Real("tarsus_length", p.tarsus_length, 0.01, 0.5, "m", "tarsus (foot) capsule length; rubber(20) contact");
  v.Real("servo_power", p.servo_power, 0, 100, "N·m",
         "hip servo power F: torque limit F·tanh(|2·error/range| + servo_damping)");
  v.Real("servo_damping", p.servo_damping, 0, 10, "", "damp term of the servo torque law");
  v.Real("servo_velocity", p.servo_velocity, 0.1, 1000, "rad/s", "servo V: commanded velocity (V/2)·error");
  v.Real("updown_limit", p.updown_limit, 0.05, 1.4, "rad", "hip up/down range ±; sensor = angle / limit");
  v.Real("frontback_limit", p.frontback_limit, 0.05, 1.4, "rad", "hip front/back range ±; sensor = angle / limit");
  v.Real("knee_stiffness", p.knee_stiffness, 0, 50, "N·m/rad", "passive knee spring, held at angle 0");
  v.Real("knee_damping", p.knee_damping, 0, 0.4, "N·m·s/rad", "passive knee damping");
  v.Real("knee_limit", p.knee_limit, 0.05, 2.5, "rad", "knee range ± (hard stops)");
  v.Real("tarsus_stiffness", p.tarsus_stiffness, 0, 5, "N·m/rad", "passive tarsus spring, held at angle 0");
  v.Real("tarsus_damping", p.tarsus_damping, 0, 0.015, "N·m·s/rad",
         "passive tarsus damping (explicit torque: larger values are unstable for the light tarsus)");
  v.Real("tarsus_limit", p.tarsus_limit, 0.05, 2.5, "rad", "tarsus range ± (hard stops)");
  v.Real("gravity", p.gravity, 0, 100, "m/s²",
         "gravitational acceleration (6 as in the reference simulation, docs/robots.md)");
  v.Int("substeps", p.substeps, 1, 20, "", "physics steps per 0.01 s control step (2: control every 2nd step)");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Bool("hang", p.hang,
         "hold the trunk fixed in the air, feet 0.3 m above the ground (scaffolding, thesis Sec 3.2.5)");
  v.Real("x0", p.x0, -200, 200, "m", "start position x of the trunk centre");
  v.Real("y0", p.y0, -200, 200, "m", "start position y of the trunk centre");
  v.Real("yaw0", p.yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: forward along +x)");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster trunk fails the trial");
}

class Hexapod final : public ArenaRobotConfig<robots::HexapodParams, robots::HexapodWorld> {
 public:
  using ArenaRobotConfig::ArenaRobotConfig;
  std::vector<MetricDef> Metrics() const override {
    return {PlanarMetrics(*Coverage()),
            // the mean signed speed along the trunk's forward axis (the Ch. 5 reward)
            MeanOfState("sagittal_speed", "world/velocity", "v_forward", false)};
  }
};

}  // namespace

RobotKind HexapodRobotKind() {
  auto k = MakeKind<RobotKind, Hexapod>("robot", "hexapod", [](auto& v, auto& p) { Visit(v, p); });
  k.plot = ArenaPathPlot("hexapod");
  return k;
}

}  // namespace homeo::engine::kinds
