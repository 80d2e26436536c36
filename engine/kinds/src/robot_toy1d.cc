// robot.kind = "toy1d": the one-dimensional toy system x_{t+1} = α·y_t + ζ (thesis Sec 3.2.4).

#include "homeo/analysis/metrics.h"
#include "homeo/kinds/registry.h"
#include "homeo/robots/toy1d.h"

namespace homeo::engine::kinds {
namespace {

/// Sign changes of the sensor x (the controller's oscillation, thesis Fig 3.2).
class SignChangeMetric final : public MetricGroup {
 public:
  void Add(const Eigen::VectorXd& x, const Eigen::VectorXd&) override { sign_.Add(x[0]); }
  void Values(std::vector<double>& out) const override { out.push_back(static_cast<double>(sign_.Value())); }

 private:
  analysis::SignChanges sign_;
};

class Toy1d final : public RobotConfigOf<robots::Toy1dParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<robots::World> MakeWorld(Rng& rng) const override {
    return std::make_unique<robots::Toy1dWorld>(params, rng);
  }
  std::vector<MetricDef> Metrics() const override {
    return {{{"sign_changes"}, [](const StateLayout&) { return std::make_unique<SignChangeMetric>(); }}};
  }
};

}  // namespace

RobotKind Toy1dRobotKind() {
  auto k = MakeKind<RobotKind, Toy1d>("robot", "toy1d", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = TrajectoryPlotDef{"t",
                             {"x[0]", "controller/C[0,0]", "controller/h[0,0]"},
                             false,
                             "Toy system: sensor x, controller c and h over time (thesis Fig 3.2)",
                             {}};
  return k;
}

}  // namespace homeo::engine::kinds
