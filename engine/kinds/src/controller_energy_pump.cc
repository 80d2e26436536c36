// controller.kind = "energy_pump": a hand-made swing-up controller for the pendulum task, the
// positive control of the RL studies (docs/rl.md): it does not learn. Outside the catch zone it
// pumps energy (full command along ω while the energy E = ½ω² + g(cos θ − 1) is below that of
// the upright rest, E = 0), then coasts; within `catch_angle` of upright a PD law holds it:
// y = clip(−(kp·θ + kd·ω), ±1). State s = (θ, ω) of the task, θ = 0 upright.

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "homeo/kinds/registry.h"

namespace homeo::engine::kinds {
namespace {

struct EnergyPumpParams {
  double gravity = 9.8;
  double catch_angle = 0.6;
  double kp = 4.0;
  double kd = 1.0;

  template <class V>
  void Visit(V& v) {
    v.Real("gravity", gravity, 0, 100, "m/s²", "g of its energy estimate (per unit m l²), the pendulum's 9.8");
    v.Real("catch_angle", catch_angle, 0.01, 3.14, "rad", "within this of upright the PD law holds the pendulum");
    v.Real("kp", kp, 0, 1000, "1/rad", "PD gain on θ, in commands (×5 N·m with the pendulum's torque limit)");
    v.Real("kd", kd, 0, 1000, "s/rad", "PD gain on ω, in commands");
  }
};

class Pump final : public learners::EpisodicAgent {
 public:
  explicit Pump(const EnergyPumpParams& p) : p_(p) {}
  void BeginEpisode() override {}
  void Step(const Eigen::VectorXd& /*x*/, const Eigen::VectorXd& s, double /*r*/, Eigen::VectorXd& y) override {
    Command(s, y);
  }
  void EndEpisode(const Eigen::VectorXd&, double) override {}
  double Value(const Eigen::VectorXd&) const override { return std::numeric_limits<double>::quiet_NaN(); }
  void Policy(const Eigen::VectorXd& s, Eigen::VectorXd& y) const override { Command(s, y); }
  double LastValue() const override { return std::numeric_limits<double>::quiet_NaN(); }
  double LastTdError() const override { return std::numeric_limits<double>::quiet_NaN(); }
  double LastSigma() const override { return 0.0; }
  std::vector<learners::NamedMatrix> Parameters() const override { return {}; }
  bool Finite() const override { return true; }
  void VisitState(learners::StateArchive& a) override { a.Tag("agent/energy_pump"); }  // no mutable state

 private:
  void Command(const Eigen::VectorXd& s, Eigen::VectorXd& y) const {
    const double th = s[0], w = s[1];
    if (std::abs(th) < p_.catch_angle) {
      y[0] = std::clamp(-(p_.kp * th + p_.kd * w), -1.0, 1.0);
    } else {
      const double energy = 0.5 * w * w + p_.gravity * (std::cos(th) - 1);
      y[0] = energy < 0 ? (w >= 0 ? 1.0 : -1.0) : 0.0;
    }
  }
  EnergyPumpParams p_;
};

class EnergyPump final : public ControllerConfigOf<EnergyPumpParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int, int, const ModelConfig*, Rng&) const override {
    throw std::logic_error("controller.kind = \"energy_pump\" runs only in a learning run (it needs a [task])");
  }
  std::unique_ptr<learners::EpisodicAgent> MakeAgent(int /*n*/, int m, const std::vector<StateAxis>& state,
                                                     double /*dt*/, const ModelConfig*, Rng&) const override {
    if (state.size() != 2 || m != 1)
      throw std::invalid_argument("controller.kind = \"energy_pump\" needs a task with the state (θ, ω) and one motor");
    return std::make_unique<Pump>(params);
  }
};

}  // namespace

ControllerKind EnergyPumpControllerKind() {
  auto k = MakeKind<ControllerKind, EnergyPump>("controller", "energy_pump", [](auto& v, auto& p) { p.Visit(v); });
  k.episodic = true;
  return k;
}

}  // namespace homeo::engine::kinds
