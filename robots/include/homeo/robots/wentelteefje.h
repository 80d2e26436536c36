#pragma once
// Wentelteefje (docs/robots.md, thesis Sec 3.2.5.2, Fig 3.8; Sec 5.3): the "curl-up" creature after
// Escher. A sphere head and a chain of six capsule segments (three trunk segments carrying the
// legs, three tapering tail segments), joined by six two-axis spine joints (pitch, yaw): 12 body
// DoF, each a servo, each sensing its angle relative to the next segment. Six legs, one pair per
// trunk segment: fully rotating legs on a velocity-motor hip hinge (default), or two-axis servo
// legs like the hexapod's.

#include <array>
#include <memory>
#include <string>

#include "homeo/core/rng.h"
#include "homeo/robots/noise.h"
#include "homeo/robots/terrain.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct WentelteefjeParams {
  TerrainParams terrain;
  double segment_length = 0.3;
  double segment_radius = 0.07;
  double tail_taper = 0.8;
  double segment_mass = 0.1;
  double head_radius = 0.1;
  double head_mass = 0.15;
  double neck_gap = 0.08;
  double pitch_limit = 1.2;
  double yaw_limit = 0.5;
  double stop_factor = 1.3;
  double servo_power = 6.0;
  double servo_damping = 0.2;
  double servo_velocity = 20.0;
  std::string legs = "rotating";
  double leg_length = 0.2;
  double leg_radius = 0.025;
  double leg_mass = 0.02;
  double leg_speed = 6.0;
  double leg_torque = 1.5;
  std::string leg_sensor = "rate";
  double leg_swing_limit = 1.0;
  double leg_lift_limit = 0.6;
  double leg_servo_power = 2.0;
  double gravity = 9.81;
  int substeps = 2;
  int max_contacts = 3;
  double sensor_noise = 0.05;
  double sensor_noise_tau = 1.0;
  bool hang = false;
  double hang_time = 0.0;  ///< s; > 0: the hanging scaffolding is released after this time
  double x0 = 0.0, y0 = 0.0;
  double yaw0 = 0.0;
  double max_speed = 20.0;

  bool RotatingLegs() const { return legs == "rotating"; }

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    terrain.Visit(v);
    v.Real("segment_length", segment_length, 0.1, 2, "m",
           "joint-to-joint length of each of the six body segments (capsules; three trunk, three tail)");
    v.Real("segment_radius", segment_radius, 0.02, 0.5, "m",
           "trunk segment capsule radius (the tail segments taper from it by tail_taper each)");
    v.Real("tail_taper", tail_taper, 0.3, 1, "", "each tail segment's radius is this fraction of the one before");
    v.Real("segment_mass", segment_mass, 0.01, 20, "kg",
           "mass of a trunk segment; a tail segment's mass scales with its radius squared");
    v.Real("head_radius", head_radius, 0.02, 1, "m", "head sphere radius");
    v.Real("head_mass", head_mass, 0.01, 20, "kg", "head mass");
    v.Real("neck_gap", neck_gap, 0, 0.5, "m", "gap between the neck joint and the head sphere's surface");
    v.Real("pitch_limit", pitch_limit, 0.1, 1.5, "rad",
           "spine pitch range ± (servo targets); sensor = angle / limit; +: bends the back (head and tail up)");
    v.Real("yaw_limit", yaw_limit, 0.05, 1.2, "rad", "spine yaw range ±; sensor = angle / limit; +: bends left");
    v.Real("stop_factor", stop_factor, 1, 1.3, "", "spine and servo-leg hard stops at this multiple of the range");
    v.Real("servo_power", servo_power, 0, 100, "N·m",
           "spine servo power F: torque limit F·tanh(|2·error/range| + servo_damping)");
    v.Real("servo_damping", servo_damping, 0, 10, "",
           "damp term of the spine servos' torque law: F·tanh(damp) is left at the set point to hold the body");
    v.Real("servo_velocity", servo_velocity, 0.1, 1000, "rad/s",
           "servo V of the spine and servo legs: commanded velocity (V/2)·error");
    v.Choice("legs", legs, {"rotating", "servo"},
             "\"rotating\": each leg turns fully about a lateral hip hinge driven by a velocity motor, one motor "
             "and one sensor per leg (n = m = 18); \"servo\": each hip is a two-axis servo like the hexapod's "
             "(front/back swing, sideways lift), two motors and two sensors per leg (n = m = 24)");
    v.Real("leg_length", leg_length, 0.05, 1, "m", "leg capsule length, hip to the foot cap's centre");
    v.Real("leg_radius", leg_radius, 0.005, 0.2, "m", "leg capsule radius");
    v.Real("leg_mass", leg_mass, 0.001, 5, "kg", "mass of each leg");
    v.Real("leg_speed", leg_speed, 0.1, 100, "rad/s",
           "rotating legs: command u sets the hip's motor velocity u·leg_speed (+: turning like a wheel rolling "
           "forward)");
    v.Real("leg_torque", leg_torque, 0, 100, "N·m", "rotating legs: torque limit of each hip motor");
    v.Choice("leg_sensor", leg_sensor, {"rate", "sin", "angle"},
             "rotating legs: what each leg's sensor reads: \"rate\", the hip's angular rate / leg_speed (like the "
             "rover's wheel sensors); \"sin\", the sine of the leg angle (0: pointing down); \"angle\", the leg "
             "angle wrapped to (−π, π] divided by π");
    v.Real("leg_swing_limit", leg_swing_limit, 0.05, 1.5, "rad",
           "servo legs: front/back swing range ±; sensor = angle / limit; +: foot forward");
    v.Real("leg_lift_limit", leg_lift_limit, 0.05, 1.2, "rad",
           "servo legs: sideways lift range ±; sensor = angle / limit; +: foot outwards and up");
    v.Real("leg_servo_power", leg_servo_power, 0, 100, "N·m",
           "servo legs: servo power F (torque limit F·tanh(|2·error/range| + servo_damping))");
    v.Real("gravity", gravity, 0, 100, "m/s²", "gravitational acceleration");
    v.Int("substeps", substeps, 1, 20, "", "physics steps per 0.01 s control step");
    v.Int("max_contacts", max_contacts, 1, 10, "", "contact points per colliding geom pair");
    v.Real("sensor_noise", sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
    v.Real("sensor_noise_tau", sensor_noise_tau, 0.001, 1, "",
           "colour τ of the sensor noise: each channel low-passes its uniform draws, m ← (1−τ)·m + √τ·u; "
           "1 = white, 0.1 = the reference simulator's coloured noise (docs/robots.md)");
    v.Bool("hang", hang,
           "hold the middle trunk segment fixed in the air, feet 0.3 m above the ground (scaffolding, thesis "
           "Sec 3.2.5.2)");
    v.Real("hang_time", hang_time, 0, 1e6, "s",
           "with hang: release the body after this time and let it drop to the ground (0: hang for the whole "
           "trial)");
    v.Real("x0", x0, -200, 200, "m", "start position x of the middle trunk segment");
    v.Real("y0", y0, -200, 200, "m", "start position y of the middle trunk segment");
    v.Real("yaw0", yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: head towards +x)");
    v.Real("max_speed", max_speed, 0.1, 1000, "m/s", "a faster centre of mass fails the trial");
  }
};

class WentelteefjeWorld final : public World {
 public:
  static constexpr int kSegments = 6;     ///< body segments behind the head: 3 trunk, 3 tail
  static constexpr int kSpineJoints = 6;  ///< neck + 5 between segments, two axes each
  static constexpr int kLegs = 6;

  WentelteefjeWorld(const WentelteefjeParams& p, Rng& rng);
  ~WentelteefjeWorld() override;
  int SensorCount() const override { return Channels(p_); }
  int MotorCount() const override { return Channels(p_); }
  /// Spine joint k (0: neck, head–trunk 1; 1, 2: trunk; 3: trunk–tail; 4, 5: tail) gives
  /// x_{2k} = pitch angle / pitch_limit (+: the segment behind it turned up, the back bending
  /// hollow), x_{2k+1} = yaw angle / yaw_limit (+: turned left). Then the legs (front-left,
  /// front-right, middle-left, middle-right, rear-left, rear-right): rotating legs one value each,
  /// x_{12+l} (leg_sensor); servo legs two, x_{12+2l} = swing / leg_swing_limit (+: foot forward),
  /// x_{13+2l} = lift / leg_lift_limit (+: foot outwards). Plus noise.
  void Sense(Eigen::VectorXd& x) override;
  /// y in the same order: spine and servo-leg targets in [−1, 1] over each axis' range; rotating
  /// legs: motor velocity y·leg_speed.
  void Act(const Eigen::VectorXd& y) override;
  std::vector<std::string> SensorNames() const override;
  std::vector<std::string> MotorNames() const override;
  /// "pose" of the middle trunk segment (x, y, z, qw, qx, qy, qz); "world/com": the centre of mass'
  /// position and velocity (x, y, z, vx, vy, vz) and its horizontal speed; "world/roll": the
  /// accumulated rotation of the first trunk segment about its lateral axis in turns
  /// (+: head up and back, curling backwards over the tail).
  std::vector<StateGroup> StateGroups() const override;
  void State(Eigen::VectorXd& s) const override;
  std::optional<WorldFault> Check() const override;

  /// Pitch (axis 0) or yaw (axis 1) angle of spine joint k (rad), without noise.
  double SpineAngle(int joint, int axis) const;
  /// Rotating legs: the hip angle of leg l (rad, wrapped to (−π, π], 0: pointing down, + turning like
  /// a wheel rolling forward) and its rate (rad/s). Servo legs: axis 0 swing, axis 1 lift.
  double LegAngle(int leg, int axis = 0) const;
  double LegRate(int leg) const;
  /// The accumulated rotation (rad) of the first trunk segment about its lateral axis since the
  /// start, + head up and back.
  double Roll() const;
  /// Centre of mass of the whole robot (m) and its velocity (m/s).
  std::array<double, 3> CentreOfMass() const;
  std::array<double, 3> CentreOfMassVelocity() const;
  /// True while the hanging scaffolding holds the body.
  bool Hanging() const;
  /// Diameter used for the coverage grid (m): the trunk's length, three segments.
  static double Diameter(const WentelteefjeParams& p) { return 3 * p.segment_length; }
  static int Channels(const WentelteefjeParams& p) { return 2 * kSpineJoints + (p.RotatingLegs() ? 1 : 2) * kLegs; }

 private:
  struct Impl;
  WentelteefjeParams p_;
  Rng& rng_;
  SensorNoise noise_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace homeo::robots
