#pragma once
// Hexapod (docs/robots.md, thesis Sec 3.2.5 and 5.5.2.2): a box trunk with six legs; each hip a
// universal joint driven by a two-axis servo (up/down, front/back), 12 DoF; passive spring knees
// and tarsi; rubber feet. Sensors are the 12 hip angles scaled to [−1, 1].

#include <array>
#include <memory>

#include "homeo/core/rng.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/noise.h"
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
  TerrainParams terrain;
  double trunk_length = 1.0;
  double trunk_width = 1.0 / 3;
  double trunk_height = 1.0 / 8;
  double mass = 1.0;
  double trunk_mass_fraction = 0.5;
  double leg_length = 0.6;
  double leg_radius = 0.04;
  double tarsus_length = 0.15;
  double tarsus_radius = 0.01875;
  double hip_drop = 1.0 / 3;
  double leg_spacing = 0.45;
  double thigh_slope = 0.0;
  double leg_spread = 0.2617993877991494;
  double knee_bend = 1.5;
  double tarsus_bend = 0.2617993877991494;
  double servo_power = 1.5;
  double servo_damping = 0.0;
  double servo_velocity = 30.0;
  double stop_factor = 1.3;
  double updown_limit = 0.9;
  double frontback_limit = 1.3;
  double knee_stiffness = 0.8;
  double knee_damping = 0.01;
  double knee_max_torque = 0.8;
  double knee_limit = 1.8;
  double tarsus_stiffness = 0.2;
  double tarsus_damping = 0.002;
  double tarsus_limit = 1.8;
  bool rubber_body = true;
  double gravity = 6.0;
  double upright_angle = 1.5707963267948966;
  double upright_torque = 30.0;
  int substeps = 2;
  int max_contacts = 3;
  double sensor_noise = 0.05;
  double sensor_noise_tau = 1.0;
  bool sense_rates = false;
  double rate_scale = 4.0;
  bool hang = false;
  double hang_time = 0.0;  ///< s; > 0: the hanging scaffolding is released after this time
  double x0 = 0.0, y0 = 0.0;
  double yaw0 = 0.0;
  double roll0 = 0.0;
  double max_speed = 20.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    terrain.Visit(v);
    v.Real("trunk_length", trunk_length, 0.2, 5, "m", "trunk box along the forward axis (also the coverage diameter)");
    v.Real("trunk_width", trunk_width, 0.05, 5, "m", "trunk box width");
    v.Real("trunk_height", trunk_height, 0.02, 2, "m", "trunk box height");
    v.Real("mass", mass, 0.05, 100, "kg", "total mass");
    v.Real("trunk_mass_fraction", trunk_mass_fraction, 0.1, 0.95, "",
           "share of the mass in the trunk; thigh and shin each get a twelfth of the rest, the tarsus a tenth of that "
           "(so the total is (1 + (1 − share)/20) × mass, as in the reference simulator)");
    v.Real("leg_length", leg_length, 0.1, 3, "m", "thigh + shin, two capsules of half this length");
    v.Real("leg_radius", leg_radius, 0.005, 0.2, "m", "thigh and shin capsule radius");
    v.Real("tarsus_length", tarsus_length, 0.01, 0.5, "m", "tarsus (foot) capsule length");
    v.Real("tarsus_radius", tarsus_radius, 0.005, 0.1, "m", "tarsus capsule radius");
    v.Real("hip_drop", hip_drop, 0, 0.5, "", "hips sit this fraction of the trunk height below the trunk centre");
    v.Real("leg_spacing", leg_spacing, 0.1, 0.5, "",
           "front and rear hips at ± this fraction of the trunk length from the middle hips");
    v.Real("thigh_slope", thigh_slope, -0.5, 1.2, "rad",
           "thigh below the horizontal at up/down angle 0 (0: horizontal, as in the reference simulator)");
    v.Real("leg_spread", leg_spread, 0, 0.8, "rad", "front legs point forwards, rear legs backwards by this angle");
    v.Real("knee_bend", knee_bend, 0, 2.5, "rad", "shin below the thigh's line at knee angle 0 (1.5: nearly vertical)");
    v.Real("tarsus_bend", tarsus_bend, 0, 1, "rad",
           "tarsus turned outwards from the shin's line (front and rear tarsi also forwards/backwards) by this angle");
    v.Real("servo_power", servo_power, 0, 100, "N·m",
           "hip servo power F: torque limit F·tanh(|2·error/range| + servo_damping)");
    v.Real("servo_damping", servo_damping, 0, 10, "",
           "damp term of the servo torque law (0 as in the reference simulator: no torque at the set point)");
    v.Real("servo_velocity", servo_velocity, 0.1, 1000, "rad/s", "servo V: commanded velocity (V/2)·error");
    v.Real("stop_factor", stop_factor, 1, 2, "", "hip hard stops at this multiple of the servo range");
    v.Real("updown_limit", updown_limit, 0.05, 1.4, "rad", "hip up/down range ±; sensor = angle / limit");
    v.Real("frontback_limit", frontback_limit, 0.05, 1.4, "rad", "hip front/back range ±; sensor = angle / limit");
    v.Real("knee_stiffness", knee_stiffness, 0, 50, "N·m/rad",
           "passive knee spring, held at angle 0 (the reference simulator's KP 0.8)");
    v.Real("knee_damping", knee_damping, 0, 0.4, "N·m·s/rad", "passive knee damping");
    v.Real("knee_max_torque", knee_max_torque, 0, 50, "N·m", "the knee spring's torque is clipped to ± this");
    v.Real("knee_limit", knee_limit, 0.05, 2.5, "rad", "knee range ± (hard stops)");
    v.Real("tarsus_stiffness", tarsus_stiffness, 0, 5, "N·m/rad", "passive tarsus spring, held at angle 0");
    v.Real("tarsus_damping", tarsus_damping, 0, 0.01, "N·m·s/rad",
           "passive tarsus damping (explicit torque: larger values are unstable for the light tarsus)");
    v.Real("tarsus_limit", tarsus_limit, 0.05, 2.5, "rad", "tarsus range ± (hard stops)");
    v.Bool("rubber_body", rubber_body,
           "trunk, thighs and shins of rubber(20) like the tarsi (the reference simulator); false: plastic");
    v.Real("gravity", gravity, 0, 100, "m/s²",
           "gravitational acceleration (6 as in the reference simulation, docs/robots.md: the hip servos are soft, "
           "at 9.81 the trunk sags by about 0.2 of their range)");
    v.Real("upright_angle", upright_angle, 0.1, 3.141592653589793, "rad",
           "the upright operator acts once the trunk's up axis tilts more than this from the vertical, until it is "
           "back within half of it (the reference simulator's operator that keeps the robot from falling over)");
    v.Real("upright_torque", upright_torque, 0, 1000, "N·m/rad",
           "upright operator: torque k·(tilt − upright_angle/2 + 0.1) towards upright, k growing by 1 % per control "
           "step while it acts (30 as in the reference simulator); 0 switches it off");
    v.Int("substeps", substeps, 1, 20, "", "physics steps per 0.01 s control step (2: control every 2nd step)");
    v.Int("max_contacts", max_contacts, 1, 10, "",
          "contact points per colliding geom pair (the reference simulator allows many more; 3 keeps the step fast)");
    v.Real("sensor_noise", sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
    v.Real("sensor_noise_tau", sensor_noise_tau, 0.001, 1, "",
           "colour τ of the sensor noise: each channel low-passes its uniform draws, m ← (1−τ)·m + √τ·u; "
           "1 = white, 0.1 = the reference simulator's coloured noise (docs/robots.md)");
    v.Bool("sense_rates", sense_rates,
           "12 more sensors after the angles: each hip axis' angular rate / rate_scale (n = 24; the Ch. 5 hexapod "
           "senses each axis' angle and rate, thesis Sec 5.5.2.2)");
    v.Real("rate_scale", rate_scale, 0.01, 1000, "rad/s", "with sense_rates: a rate sensor reads rate / rate_scale");
    v.Bool("hang", hang,
           "hold the trunk fixed in the air, feet 0.3 m above the ground (scaffolding, thesis Sec 3.2.5)");
    v.Real("hang_time", hang_time, 0, 1e6, "s",
           "with hang: release the trunk after this time and let it drop to the ground (0: hang for the "
           "whole trial)");
    v.Real("x0", x0, -200, 200, "m", "start position x of the trunk centre");
    v.Real("y0", y0, -200, 200, "m", "start position y of the trunk centre");
    v.Real("yaw0", yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: forward along +x)");
    v.Real("roll0", roll0, -3.141592653589793, 3.141592653589793, "rad",
           "start roll about the forward axis (π: upside down, as the reference simulator's demo drops it)");
    v.Real("max_speed", max_speed, 0.1, 1000, "m/s", "a faster trunk fails the trial");
  }
};

class HexapodWorld final : public World {
 public:
  HexapodWorld(const HexapodParams& p, Rng& rng);
  ~HexapodWorld() override;
  int SensorCount() const override { return p_.sense_rates ? 24 : 12; }
  int MotorCount() const override { return 12; }
  /// Leg l (front-left, front-right, middle-left, middle-right, rear-left, rear-right) gives
  /// x_{2l} = up/down angle / updown_limit (+1: leg up), x_{2l+1} = front/back angle /
  /// frontback_limit (+1: foot forward), plus noise; with sense_rates, x_{12+2l}, x_{13+2l} are
  /// the same axes' angular rates / rate_scale, plus noise.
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
  SensorNoise noise_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
