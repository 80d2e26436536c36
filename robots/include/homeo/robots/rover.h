#pragma once
// Four-wheeled rover (docs/robots.md "FourWheeled"/"Nimm4", thesis Ch. 4) in a walled square arena
// whose floor is a field of regular bumps or a lattice of boxes (homeo/robots/terrain.h);
// difficulty α ∈ [0, 1] scales their height.

#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/noise.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct RoverParams {
  TerrainParams terrain;
  // robot
  double length = 0.5;
  double radius = 0.25;
  double body_mass = 8.0;
  double wheel_radius = 1.0 / 6.0;
  double wheel_mass = 1.0;
  double max_wheel_rate = 15.0;
  double max_torque = 3.0;
  double sensor_noise = 0.1;
  double sensor_noise_tau = 1.0;
  // start pose
  double x0 = 0.0, y0 = 0.0;
  double yaw0 = 0.0;
  double roll0 = 0.0;
  double max_speed = 50.0;
  bool end_upside_down = false;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    terrain.Visit(v);
    v.Real("length", length, 0.1, 2, "m", "body capsule length (cylinder part), along x");
    v.Real("radius", radius, 0.05, 1, "m", "body capsule radius");
    v.Real("body_mass", body_mass, 0.1, 100, "kg", "body mass");
    v.Real("wheel_radius", wheel_radius, 0.02, 1, "m", "wheel radius");
    v.Real("wheel_mass", wheel_mass, 0.01, 20, "kg", "mass of each wheel");
    v.Real("max_wheel_rate", max_wheel_rate, 0.1, 100, "rad/s",
           "wheel rate at motor command ±1; sensors are wheel rates / max_wheel_rate");
    v.Real("max_torque", max_torque, 0, 100, "N·m", "torque limit of each wheel motor");
    v.Real("sensor_noise", sensor_noise, 0, 1, "",
           "amplitude of uniform noise added to every sensor (0.1: LpzRobots' default)");
    v.Real("sensor_noise_tau", sensor_noise_tau, 0.001, 1, "",
           "colour τ of the sensor noise: each channel low-passes its uniform draws, m ← (1−τ)·m + √τ·u; "
           "1 = white, 0.1 = the reference simulator's coloured noise (docs/robots.md)");
    v.Real("x0", x0, -200, 200, "m", "start position x of the body centre");
    v.Real("y0", y0, -200, 200, "m", "start position y of the body centre");
    v.Real("yaw0", yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: along +x)");
    v.Real("roll0", roll0, -3.141592653589793, 3.141592653589793, "rad",
           "start roll about the body's long axis (π: on its back)");
    v.Real("max_speed", max_speed, 0.1, 1000, "m/s", "a faster body fails the trial");
    v.Bool("end_upside_down", end_upside_down,
           "end the trial (as done, end_reason \"upside down\") once the body has been upside down for 1 s, as "
           "the thesis's Ch. 4 program does");
  }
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
  /// "upside down" with end_upside_down, once the body's up axis has pointed below the horizon for
  /// kUpsideDownSteps control steps in a row.
  std::optional<std::string> Ended() const override;
  static constexpr int kUpsideDownSteps = 100;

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
  SensorNoise noise_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
