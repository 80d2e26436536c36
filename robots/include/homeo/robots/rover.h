#pragma once
// Four-wheeled rover (docs/robots.md "FourWheeled"/"Nimm4", thesis Ch. 4) in a walled square arena
// whose floor is an ODE heightfield of regular bumps; difficulty α ∈ [0, 1] scales their height.

#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct RoverParams {
  TerrainParams terrain;  ///< the arena; the coverage grid has cells of twice the rover's
                          ///< diameter (20×20 by default)
  // robot
  double length = 0.5;              ///< m, body capsule length (cylinder part), along x
  double radius = 0.25;             ///< m, body capsule radius
  double body_mass = 8.0;           ///< kg
  double wheel_radius = 1.0 / 6.0;  ///< m
  double wheel_mass = 1.0;          ///< kg per wheel
  double max_wheel_rate = 15.0;     ///< rad/s at motor command ±1 (sensor = rate / max_wheel_rate)
  double max_torque = 3.0;          ///< N·m per wheel motor
  double sensor_noise = 0.1;        ///< amplitude of uniform noise added to each sensor (LpzRobots default)
  // start pose
  double x0 = 0.0, y0 = 0.0;  ///< m, start position of the body centre
  double yaw0 = 0.0;          ///< rad, start heading (0: along +x)
  double max_speed = 50.0;    ///< m/s; a faster body is a physical fault
};

class RoverWorld final : public World {
 public:
  RoverWorld(const RoverParams& p, Rng& rng);
  ~RoverWorld() override;
  int SensorCount() const override { return 4; }
  int MotorCount() const override { return 4; }
  /// x_i = wheel i angular rate / max_wheel_rate (+ noise); wheels front-left, front-right,
  /// rear-left, rear-right.
  void Sense(Eigen::VectorXd& x) override;
  /// Velocity motors: target rate = y_i · max_wheel_rate, torque ≤ max_torque.
  void Act(const Eigen::VectorXd& y) override;
  std::vector<std::string> SensorNames() const override;
  std::vector<std::string> MotorNames() const override;
  /// "pose": body x, y, z (m) and orientation quaternion w, x, y, z; "world/velocity": vx, vy (m/s).
  std::vector<StateGroup> StateGroups() const override;
  void State(Eigen::VectorXd& s) const override;
  std::optional<WorldFault> Check() const override;

  /// Terrain height (m) at world (x, y).
  double TerrainHeight(double x, double y) const { return robots::TerrainHeight(p_.terrain, x, y); }
  /// Diameter used for the coverage grid (m): the body's full length.
  static double Diameter(const RoverParams& p) { return p.length + 2 * p.radius; }
  /// Cells per side of the coverage grid over the arena: cell side ≈ 2 · diameter.
  static int CoverageCells(const RoverParams& p) { return robots::CoverageCells(p.terrain, Diameter(p)); }

 private:
  struct Impl;
  RoverParams p_;
  Rng& rng_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
