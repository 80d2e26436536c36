// robot.kind = "sphere": the spherical robot with three internal masses on sliders (thesis Sec 3.3).

#include "homeo/kinds/registry.h"
#include "homeo/robots/sphere.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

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
  auto k = MakeKind<RobotKind, Sphere>("robot", "sphere", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = ArenaPathPlot("sphere");
  return k;
}

}  // namespace homeo::engine::kinds
