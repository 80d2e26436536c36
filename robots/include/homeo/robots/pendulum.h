#pragma once
// ODE pendulum (thesis Sec 3.2.5.1, ROBOTS.md): point-like mass m on a massless arm of length l,
// hinge at the origin about the y axis, θ = 0 upright, θ = ±π hanging. Torque motor.

#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct PendulumParams {
  double mass = 1.0;        ///< kg
  double length = 1.0;      ///< m, pivot to mass centre
  double friction = 0.01;   ///< N·m·s/rad, viscous pivot friction μ
  double gravity = 9.8;     ///< m/s²
  double max_torque = 5.0;  ///< N·m, torque = max_torque · y
  double theta0 = 3.141592653589793;  ///< rad, initial angle (π = hanging at rest)
  double omega0 = 0.0;      ///< rad/s, initial angular velocity
  double omega_scale = 10.0;  ///< rad/s; sensor ω / omega_scale
  double sensor_noise = 0.01; ///< amplitude of uniform noise added to each sensor
  double max_speed = 1000.0;  ///< rad/s; faster is a physical fault
};

class PendulumWorld final : public World {
 public:
  PendulumWorld(const PendulumParams& p, Rng& rng);
  ~PendulumWorld() override;
  int SensorCount() const override { return 3; }
  int MotorCount() const override { return 1; }
  /// x = (cos θ, sin θ, ω / omega_scale) + noise.
  void Sense(Eigen::VectorXd& x) override;
  void Act(const Eigen::VectorXd& y) override;
  std::vector<std::string> SensorNames() const override {
    return {"cos_theta", "sin_theta", "omega_scaled"};
  }
  std::vector<std::string> MotorNames() const override { return {"torque"}; }
  std::vector<std::string> StateNames() const override { return {"theta", "omega"}; }
  std::vector<std::string> StateUnits() const override { return {"rad", "rad/s"}; }
  void State(Eigen::VectorXd& s) const override;
  std::optional<WorldFault> Check() const override;

  double Theta() const;  ///< rad in (−π, π], 0 upright
  double Omega() const;  ///< rad/s about +y

 private:
  struct Impl;
  PendulumParams p_;
  Rng& rng_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
