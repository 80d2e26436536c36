// robot.kind = "sphere": the spherical robot with three internal masses on sliders (thesis Sec 3.3).

#include "homeo/kinds/registry.h"
#include "homeo/robots/sphere.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, robots::SphereParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("diameter", p.diameter, 0.1, 10, "m", "shell diameter");
  v.Real("shell_mass", p.shell_mass, 0.01, 100, "kg", "shell mass");
  v.Real("mass", p.mass, 0.01, 100, "kg", "each of the three internal masses");
  v.Real("travel", p.travel, 0.01, 0.35, "", "slider range ±travel·diameter (hard stops at 1.3× that)");
  v.Real("kp", p.kp, 0, 1e4, "N/m", "servo force = kp·(e + ki·∫e + kd·ė), limited to ±kp N");
  v.Real("ki", p.ki, 0, 1e3, "1/s",
         "servo integral gain, relative to kp (0.005: kp·ki = 0.5 N/(m·s), the reference simulator's KI, "
         "docs/robots.md; at 0.5 the "
         "integral cancels the masses' sag and a resting sphere rolls off on its own)");
  v.Real("kd", p.kd, 0, 1e3, "s", "servo derivative gain, relative to kp");
  v.Real("max_slider_speed", p.max_slider_speed, 0.01, 100, "m/s", "servo speed limit");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster shell fails the trial");
}

class Sphere final : public ArenaRobotConfig<robots::SphereParams, robots::SphereWorld> {
 public:
  using ArenaRobotConfig::ArenaRobotConfig;
  std::vector<MetricDef> Metrics() const override {
    return {PlanarMetrics(*Coverage()), MeanOfState("axis1_rate", "world/axis_rate", "w1", true),
            MeanOfState("axis2_rate", "world/axis_rate", "w2", true),
            MeanOfState("axis3_rate", "world/axis_rate", "w3", true)};
  }
};

}  // namespace

RobotKind SphereRobotKind() {
  auto k = MakeKind<RobotKind, Sphere>("robot", "sphere", [](auto& v, auto& p) { Visit(v, p); });
  k.plot = ArenaPathPlot("sphere");
  return k;
}

}  // namespace homeo::engine::kinds
