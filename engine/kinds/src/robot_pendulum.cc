// robot.kind = "pendulum": ODE hinge pendulum with a torque motor too weak to lift it directly
// (thesis Sec 3.2.5.1).

#include <numbers>

#include "homeo/analysis/metrics.h"
#include "homeo/kinds/registry.h"
#include "homeo/robots/pendulum.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, robots::PendulumParams& p) {
  v.Real("mass", p.mass, 1e-3, 1e3, "kg", "mass m at the end of the arm");
  v.Real("length", p.length, 1e-2, 1e2, "m", "arm length l, pivot to mass");
  v.Real("friction", p.friction, 0, 100, "N·m·s/rad", "viscous pivot friction μ");
  v.Real("gravity", p.gravity, 0, 100, "m/s²", "gravitational acceleration g");
  v.Real("max_torque", p.max_torque, 0, 1e3, "N·m", "motor torque at y = ±1 (torque = max_torque·y)");
  v.Real("theta0", p.theta0, -3.141592653589793, 3.141592653589793, "rad",
         "initial angle θ_0; 0 is upright, ±π hanging");
  v.Real("omega0", p.omega0, -100, 100, "rad/s", "initial angular velocity ω_0");
  v.Real("omega_scale", p.omega_scale, 1e-3, 1e3, "rad/s",
         "sensor x_3 = ω / omega_scale (2: ω on the scale of cos θ, sin θ in the swing-up)");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "",
         "amplitude of uniform noise added to every sensor (0.1 as in LpzRobots; the controller "
         "escapes rest by amplifying it)");
  v.Real("max_speed", p.max_speed, 1, 1e5, "rad/s", "an angular speed above this fails the trial");
  v.Real("coverage_omega", p.coverage_omega, 1e-3, 1e3, "rad/s",
         "metric only: the state_coverage grid (20×20) spans θ ∈ [−π, π], ω ∈ [−coverage_omega, coverage_omega]");
}

/// Full turns (complete 2π rotations in one direction) and the visited fraction of a 20×20
/// grid over (θ, ω) (thesis Fig 3.6).
class PendulumMetrics final : public MetricGroup {
 public:
  PendulumMetrics(double omega_range, const StateLayout& l)
      : grid_(-std::numbers::pi, std::numbers::pi, 20, -omega_range, omega_range, 20),
        theta_(l.Column("world/theta")),
        omega_(l.Column("world/omega")) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    grid_.Add(s[theta_], s[omega_]);
    turns_.Add(s[theta_]);
  }
  void Values(std::vector<double>& out) const override {
    out.push_back(static_cast<double>(turns_.Value()));
    out.push_back(grid_.Fraction());
  }

 private:
  analysis::GridCoverage grid_;
  analysis::FullTurns turns_;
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
    return {{{"full_turns", "state_coverage"},
             [omega](const StateLayout& l) { return std::make_unique<PendulumMetrics>(omega, l); }}};
  }
};

}  // namespace

RobotKind PendulumRobotKind() {
  auto k = MakeKind<RobotKind, Pendulum>("robot", "pendulum", [](auto& v, auto& p) { Visit(v, p); });
  k.plot = TrajectoryPlotDef{
      "world/theta", {"world/omega"}, false, "Pendulum: the visited state space (θ, ω) (thesis Fig 3.6)", {}};
  return k;
}

}  // namespace homeo::engine::kinds
