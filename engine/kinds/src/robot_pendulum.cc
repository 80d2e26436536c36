// robot.kind = "pendulum": ODE hinge pendulum with a torque motor too weak to lift it directly
// (thesis Sec 3.2.5.1).

#include <cmath>
#include <numbers>

#include "homeo/analysis/metrics.h"
#include "homeo/kinds/registry.h"
#include "homeo/robots/pendulum.h"

namespace homeo::engine::kinds {
namespace {

/// Full turns (complete 2π rotations in one direction; all, then those with θ increasing and
/// decreasing), the visited fraction of a 20×20 grid over (θ, ω) (thesis Fig 3.6) and `upright`,
/// the share of steps within π/4 of the upright θ = 0 (thesis Sec 3.2.5.1: it visits the upright state).
class PendulumMetrics final : public MetricGroup {
 public:
  PendulumMetrics(double omega_range, const StateLayout& l)
      : grid_(-std::numbers::pi, std::numbers::pi, 20, -omega_range, omega_range, 20),
        theta_(l.Column("world/theta")),
        omega_(l.Column("world/omega")) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    grid_.Add(s[theta_], s[omega_]);
    turns_.Add(s[theta_]);
    upright_.Add(std::abs(s[theta_]) < std::numbers::pi / 4 ? 1.0 : 0.0);
  }
  void Values(std::vector<double>& out) const override {
    out.push_back(static_cast<double>(turns_.Value()));
    out.push_back(static_cast<double>(turns_.Positive()));
    out.push_back(static_cast<double>(turns_.Negative()));
    out.push_back(grid_.Fraction());
    out.push_back(upright_.Value());
  }

 private:
  analysis::GridCoverage grid_;
  analysis::FullTurns turns_;
  analysis::Mean upright_;
  Eigen::Index theta_, omega_;
};

class Pendulum final : public RobotConfigOf<robots::PendulumParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<robots::World> MakeWorld(Rng& rng) const override {
    return std::make_unique<robots::PendulumWorld>(params, rng);
  }
  std::vector<MetricDef> Metrics() const override {
    const double omega = params.coverage_omega;
    return {{{"full_turns", "full_turns_pos", "full_turns_neg", "state_coverage", "upright"},
             [omega](const StateLayout& l) { return std::make_unique<PendulumMetrics>(omega, l); }}};
  }
};

}  // namespace

RobotKind PendulumRobotKind() {
  auto k = MakeKind<RobotKind, Pendulum>("robot", "pendulum", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = TrajectoryPlotDef{
      "world/theta",       {"world/omega"}, false, "Pendulum: the visited state space (θ, ω) (thesis Fig 3.6)", {},
      2 * std::numbers::pi};
  return k;
}

}  // namespace homeo::engine::kinds
