#pragma once
// Spherical robot with three internal masses on sliders (docs/robots.md, thesis Sec 3.3): a light
// shell rolls when the masses move its centre of gravity; servo position control of the masses.

#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/noise.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct SphereParams {
  TerrainParams terrain;
  double diameter = 1.0;
  double shell_mass = 0.3;
  double mass = 1.0;
  double travel = 0.2;
  double kp = 100.0;
  double ki = 0.5;
  double kd = 0.1;
  double max_slider_speed = 10.0;
  bool reference_pid = true;
  double spin_damping = 0.04;
  double sensor_noise = 0.05;
  double sensor_noise_tau = 1.0;
  double x0 = 0.0, y0 = 0.0;  ///< m, start position of the shell centre
  double max_speed = 50.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    terrain.Visit(v);
    v.Real("diameter", diameter, 0.1, 10, "m", "shell diameter");
    v.Real("shell_mass", shell_mass, 0.01, 100, "kg", "shell mass");
    v.Real("mass", mass, 0.01, 100, "kg", "each of the three internal masses (point-like, no collision geometry)");
    v.Real("travel", travel, 0.01, 0.35, "", "slider range ±travel·diameter (hard stops at 1.3× that)");
    v.Real("kp", kp, 0, 1e4, "N/m", "servo force = kp·(e + ki·∫e + kd·ė), limited to ±kp N");
    v.Real("ki", ki, 0, 1e3, "1/s",
           "servo integral gain, relative to kp (0.5: the reference simulator's KI, docs/robots.md; the "
           "integral cancels the masses' sag, and the resting sphere is an unstable equilibrium, as in "
           "the reference)");
    v.Real("kd", kd, 0, 1e3, "s", "servo derivative gain, relative to kp");
    v.Real("max_slider_speed", max_slider_speed, 0.01, 100, "m/s", "servo speed limit");
    v.Bool("reference_pid", reference_pid,
           "the reference simulator's servo PID (docs/robots.md \"Sphere\"): the derivative term acts on the "
           "change of the error (the target's included), kd·Δe/Δt clipped to ±0.9, and ki·∫e is clipped to ±0.5; "
           "off: homeo's former servo, kd acting on the slider velocity alone, unclipped, and ∫e clipped to ±1");
    v.Real("spin_damping", spin_damping, 0, 10, "N·m·s",
           "torque −spin_damping·ω_z on the shell about the vertical while |ω_z| > 0.2 rad/s (the reference "
           "simulator slows the spin friction does not catch: 0.05 × the shell's roughness 0.8 = 0.04)");
    v.Real("sensor_noise", sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
    v.Real("sensor_noise_tau", sensor_noise_tau, 0.001, 1, "",
           "colour τ of the sensor noise: each channel low-passes its uniform draws, m ← (1−τ)·m + √τ·u; "
           "1 = white, 0.1 = the reference simulator's coloured noise (docs/robots.md)");
    v.Real("max_speed", max_speed, 0.1, 1000, "m/s", "a faster shell fails the trial");
  }
};

class SphereWorld final : public World {
 public:
  SphereWorld(const SphereParams& p, Rng& rng);
  ~SphereWorld() override;
  int SensorCount() const override { return 3; }
  int MotorCount() const override { return 3; }
  /// x_i = world z-component of body axis i (third row of the rotation matrix) + noise.
  void Sense(Eigen::VectorXd& x) override;
  /// y_i ∈ [−1, 1]: target slider position y·travel·diameter of servo i, the shell's offset from
  /// mass i along body axis i (as in the reference robot): y_i = +1 puts mass i at
  /// −travel·diameter on axis i, towards the axis's negative end.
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
  /// Slider position of servo i (m): the shell relative to mass i along body axis i, so the mass
  /// sits at −SliderPosition(i) from the centre.
  double SliderPosition(int i) const;

 private:
  struct Impl;
  SphereParams p_;
  Rng& rng_;
  SensorNoise noise_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
