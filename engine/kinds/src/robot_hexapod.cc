// robot.kind = "hexapod": the 12-DoF six-legged walker (thesis Secs 3.2.5.2, 5.5.2.2).

#include "homeo/kinds/registry.h"
#include "homeo/robots/hexapod.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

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
  auto k = MakeKind<RobotKind, Hexapod>("robot", "hexapod", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = ArenaPathPlot("hexapod");
  return k;
}

}  // namespace homeo::engine::kinds
