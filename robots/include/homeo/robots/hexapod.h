#pragma once
// Hexapod (docs/robots.md, thesis Sec 3.2.5 and 5.5.2.2): a box trunk with six legs; each hip a
// universal joint driven by a two-axis servo (up/down, front/back), 12 DoF; passive spring knees
// and tarsi; rubber feet. Sensors are the 12 hip angles scaled to [−1, 1].

#include <array>
#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

/// Servo model of docs/robots.md (thesis eqs 2.19, 2.20) for a joint axis with range [min, max]:
/// target = min + (u + 1)(max − min)/2; commanded velocity = (V/2)·error, capped so that it
/// cannot overshoot within one physics step; torque limit = F·tanh(|2·error/(max − min)| + damp).
struct ServoCommand {
  double velocity;    ///< rad/s
  double max_torque;  ///< N·m
};
ServoCommand Servo(double u, double angle, double min, double max, double power, double damping, double max_velocity,
                   double dt);

struct HexapodParams {
  TerrainParams terrain;             ///< the arena
  double trunk_length = 1.0;         ///< m, trunk box along the forward (x) axis
  double trunk_width = 1.0 / 3;      ///< m
  double trunk_height = 1.0 / 8;     ///< m
  double mass = 1.0;                 ///< kg, total
  double trunk_mass_fraction = 0.5;  ///< share of the total mass in the trunk; the rest split over the legs
  double leg_length = 0.6;           ///< m, thigh + shin (two capsules of half that)
  double leg_radius = 0.04;          ///< m
  double tarsus_length = 0.1;        ///< m; the tarsus has a tenth of the leg's mass
  double servo_power = 1.5;          ///< N·m, F of the hip servos
  double servo_damping = 0.05;       ///< damp of the hip servos' torque law
  double servo_velocity = 10.0;      ///< rad/s, V of the hip servos
  double updown_limit = 0.9;         ///< rad, up/down range ±
  double frontback_limit = 1.3;      ///< rad, front/back range ±
  double knee_stiffness = 1.0;       ///< N·m/rad, passive knee spring held at 0
  double knee_damping = 0.05;        ///< N·m·s/rad
  double knee_limit = 1.8;           ///< rad, knee range ± (hard stops)
  double tarsus_stiffness = 0.3;     ///< N·m/rad, passive tarsus spring held at 0
  double tarsus_damping = 0.005;     ///< N·m·s/rad (explicit: must stay below ~2·I/dt of the tarsus)
  double tarsus_limit = 0.8;         ///< rad, tarsus range ± (hard stops)
  double gravity = 6.0;              ///< m/s², as in the reference simulation (docs/robots.md): the hip
                                     ///< servos are soft, at 9.81 the trunk sags ~0.2 of the range
  int substeps = 2;                  ///< physics steps per control step (docs/robots.md: control every 2nd)
  double sensor_noise = 0.05;        ///< amplitude of uniform noise added to each sensor
  bool hang = false;                 ///< trunk held fixed in the air, feet 0.3 m above the ground
  double x0 = 0.0, y0 = 0.0;         ///< m, start position of the trunk centre
  double yaw0 = 0.0;                 ///< rad, start heading (0: forward along +x)
  double max_speed = 20.0;           ///< m/s; a faster trunk is a physical fault
};

class HexapodWorld final : public World {
 public:
  HexapodWorld(const HexapodParams& p, Rng& rng);
  ~HexapodWorld() override;
  int SensorCount() const override { return 12; }
  int MotorCount() const override { return 12; }
  /// Leg l (front-left, front-right, middle-left, middle-right, rear-left, rear-right) gives
  /// x_{2l} = up/down angle / updown_limit (+1: leg up), x_{2l+1} = front/back angle /
  /// frontback_limit (+1: foot forward), plus noise.
  void Sense(Eigen::VectorXd& x) override;
  /// y in the same order: servo targets in [−1, 1] over each axis' range.
  void Act(const Eigen::VectorXd& y) override;
  std::vector<std::string> SensorNames() const override;
  std::vector<std::string> MotorNames() const override;
  /// "pose" of the trunk (x, y, z, qw, qx, qy, qz) and "world/velocity": vx, vy, vz and the
  /// signed speed along the trunk's forward axis in the horizontal plane (m/s).
  std::vector<StateGroup> StateGroups() const override;
  void State(Eigen::VectorXd& s) const override;
  std::optional<WorldFault> Check() const override;

  /// Hip angle (rad) of axis a (0: up/down, 1: front/back) of leg l, without noise.
  double HipAngle(int leg, int axis) const;
  /// Knee angle (rad) of leg l.
  double KneeAngle(int leg) const;
  /// World position of the lowest point of leg l's tarsus (m).
  std::array<double, 3> FootPosition(int leg) const;
  /// Diameter used for the coverage grid (m): the trunk length.
  static double Diameter(const HexapodParams& p) { return p.trunk_length; }

 private:
  struct Impl;
  HexapodParams p_;
  Rng& rng_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
