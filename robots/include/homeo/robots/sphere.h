#pragma once
// Spherical robot with three internal masses on sliders (docs/robots.md, thesis Sec 3.3): a light
// shell rolls when the masses move its centre of gravity; servo position control of the masses.

#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct SphereParams {
  TerrainParams terrain;    ///< the arena (the shell starts at its centre, a channel crossing)
  double diameter = 1.0;    ///< m, shell diameter
  double shell_mass = 0.3;  ///< kg
  double mass = 1.0;        ///< kg, each internal mass (point-like, no collision geometry)
  double travel = 0.2;      ///< slider range ±travel·diameter; hard stops at 1.3× that
  double kp = 100.0;        ///< servo force = kp·(e + ki·∫e + kd·ė), limited to ±kp (N)
  double ki = 0.005;        ///< integral gain relative to kp (1/s): kp·ki = 0.5 N/(m·s) is
                      ///< the reference simulator's KI, docs/robots.md; ki = 0.5 (kp·ki = 50) cancels the masses' sag
                      ///< so exactly that the resting sphere is unstable and rolls off on its own
  double kd = 0.1;                 ///< derivative gain relative to kp (s)
  double max_slider_speed = 10.0;  ///< m/s
  double sensor_noise = 0.05;      ///< amplitude of uniform noise added to each sensor
  double x0 = 0.0, y0 = 0.0;       ///< m, start position of the shell centre
  double max_speed = 50.0;         ///< m/s; a faster shell is a physical fault
};

class SphereWorld final : public World {
 public:
  SphereWorld(const SphereParams& p, Rng& rng);
  ~SphereWorld() override;
  int SensorCount() const override { return 3; }
  int MotorCount() const override { return 3; }
  /// x_i = world z-component of body axis i (third row of the rotation matrix) + noise.
  void Sense(Eigen::VectorXd& x) override;
  /// y_i ∈ [−1, 1]: target position of mass i, y·travel·diameter along body axis i.
  void Act(const Eigen::VectorXd& y) override;
  std::vector<std::string> SensorNames() const override { return {"axis1_z", "axis2_z", "axis3_z"}; }
  std::vector<std::string> MotorNames() const override { return {"mass1", "mass2", "mass3"}; }
  /// "pose" (x, y, z, qw, qx, qy, qz), "world/axis_rate": shell angular velocity about each
  /// body (mass) axis (rad/s), for analysis only.
  std::vector<StateGroup> StateGroups() const override;
  void State(Eigen::VectorXd& s) const override;
  std::optional<WorldFault> Check() const override;

  /// Diameter used for the coverage grid (m).
  static double Diameter(const SphereParams& p) { return p.diameter; }
  /// Slider position of mass i (m).
  double SliderPosition(int i) const;

 private:
  struct Impl;
  SphereParams p_;
  Rng& rng_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
