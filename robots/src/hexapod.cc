#include "homeo/robots/hexapod.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "ode_world.h"
#include "terrain.h"

namespace homeo::robots {

ServoCommand Servo(double u, double angle, double min, double max, double power, double damping, double max_velocity,
                   double dt) {
  const double range = max - min;
  const double target = min + (std::clamp(u, -1.0, 1.0) + 1.0) * range / 2;
  const double err = target - angle;
  double v = max_velocity / 2 * err;
  const double cap = std::abs(err) / dt;  // no overshoot within one step
  v = std::clamp(v, -cap, cap);
  return {v, power * std::tanh(std::abs(2 * err / range) + damping)};
}

namespace {
constexpr int kLegs = 6;
}  // namespace

struct HexapodWorld::Impl {
  // Outlive the world, whose geoms point to them.
  detail::Material plastic = detail::kPlastic, rubber = detail::Rubber(20.0);
  detail::OdeWorld world;  // owns every body, joint and geom below, the terrain's too
  std::unique_ptr<detail::Terrain> terrain;
  dBodyID trunk = nullptr;
  std::array<dBodyID, kLegs> thigh{}, shin{}, tarsus{};
  std::array<dJointID, kLegs> hip{}, knee{}, ankle{};
  dJointID hang = nullptr;
  long steps = 0;            // control steps taken, for hang_time
  bool righting = false;     // the upright operator is acting
  double righting_gain = 0;  // its current torque gain (N·m/rad)
};

namespace {
using Vec3 = std::array<double, 3>;
Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 operator*(double k, const Vec3& a) { return {k * a[0], k * a[1], k * a[2]}; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 Normalised(const Vec3& a) { return (1.0 / std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])) * a; }

// Leg l: row (0 front, 1 middle, 2 rear) and side (+1 left, −1 right).
int LegRow(int l) { return l / 2; }
double LegSide(int l) { return l % 2 == 0 ? 1.0 : -1.0; }

// One leg's rest geometry in trunk-local coordinates (forward, left, up; origin at the trunk
// centre), every joint at angle 0 (docs/robots.md "Hexapod").
struct LegGeometry {
  Vec3 hip, knee, ankle, foot;  // foot: the tarsus' far end (cap centre)
  Vec3 thigh_dir, shin_dir, tarsus_dir;
  Vec3 updown_axis;  // horizontal, normal to the leg's plane: +angle (ODE's sign) lifts the leg
  Vec3 up;           // unit vector in the leg's plane, normal to the thigh, pointing up
};

LegGeometry Leg(const HexapodParams& p, int l) {
  LegGeometry g;
  const double s = LegSide(l);
  const int row = LegRow(l);
  const double fwd = row == 0 ? 1.0 : row == 2 ? -1.0 : 0.0;  // front legs splay forwards, rear legs backwards
  const double half_leg = p.leg_length / 2;
  g.hip = {fwd * p.leg_spacing * p.trunk_length, s * p.trunk_width / 2, -p.hip_drop * p.trunk_height};
  const double spread = fwd * p.leg_spread;
  g.thigh_dir = {std::cos(p.thigh_slope) * std::sin(spread), s * std::cos(p.thigh_slope) * std::cos(spread),
                 -std::sin(p.thigh_slope)};
  g.updown_axis = Normalised(Cross({0, 0, 1}, g.thigh_dir));
  g.up = Cross(g.thigh_dir, g.updown_axis);
  auto bent = [&](double angle) { return std::cos(angle) * g.thigh_dir + (-std::sin(angle)) * g.up; };
  g.shin_dir = bent(p.knee_bend);
  const Vec3 t = bent(p.knee_bend - p.tarsus_bend);
  g.tarsus_dir = Normalised(std::cos(p.tarsus_bend) * t + (fwd * std::sin(p.tarsus_bend)) * Vec3{1, 0, 0});
  g.knee = g.hip + half_leg * g.thigh_dir;
  g.ankle = g.knee + half_leg * g.shin_dir;
  g.foot = g.ankle + p.tarsus_length * g.tarsus_dir;
  return g;
}

// A capsule body of length len along world direction d, centred at c (owned by `world`).
dBodyID Capsule(detail::OdeWorld& world, dSpaceID space, double mass, double radius, double len, const Vec3& c,
                const Vec3& d, const detail::Material* mat) {
  dBodyID b = world.Own(dBodyCreate(world.id()));
  dMass m;
  dMassSetCapsuleTotal(&m, mass, 3, radius, len);
  dBodySetMass(b, &m);
  dBodySetPosition(b, c[0], c[1], c[2]);
  dMatrix3 r;
  dRFromZAxis(r, d[0], d[1], d[2]);
  dBodySetRotation(b, r);
  dGeomID g = world.Own(dCreateCapsule(space, radius, len));
  dGeomSetBody(g, b);
  detail::OdeWorld::SetMaterial(g, mat);
  return b;
}
}  // namespace

HexapodWorld::HexapodWorld(const HexapodParams& p, Rng& rng)
    : p_(p),
      rng_(rng),
      noise_(p.sense_rates ? 24 : 12, p.sensor_noise, p.sensor_noise_tau),
      impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  dWorldID w = m.world.id();
  dWorldSetGravity(w, 0, 0, -p_.gravity);
  dSpaceID space = m.world.space();
  m.world.set_max_contacts(3);
  m.terrain = std::make_unique<detail::Terrain>(m.world, p_.terrain);

  m.world.set_max_contacts(p_.max_contacts);  // the spec key replaces the 3 above
  // Start orientation: roll0 about the trunk's forward axis, then yaw0 about the vertical.
  const double cy = std::cos(p_.yaw0), sy = std::sin(p_.yaw0), cr = std::cos(p_.roll0), sr = std::sin(p_.roll0);
  auto dir = [&](const Vec3& b) {
    const double y = cr * b[1] - sr * b[2], zz = sr * b[1] + cr * b[2];
    return Vec3{cy * b[0] - sy * y, sy * b[0] + cy * y, zz};
  };
  // Trunk-local (forward, left, up) offset to world, relative to the trunk centre at height z.
  auto at = [&](double z, const Vec3& b) { return Vec3{p_.x0, p_.y0, z} + dir(b); };
  std::array<LegGeometry, kLegs> legs;
  double z = -1e9;  // trunk height at which the lowest point just touches the terrain under it
  auto touch = [&](const Vec3& b, double radius) {
    const auto q = at(0, b);
    z = std::max(z, m.terrain->Height(q[0], q[1]) - q[2] + radius);
  };
  for (int l = 0; l < kLegs; ++l) {
    legs[static_cast<std::size_t>(l)] = Leg(p_, l);
    const LegGeometry& g = legs[static_cast<std::size_t>(l)];
    touch(g.foot, p_.tarsus_radius);
    touch(g.knee, p_.leg_radius);
    touch(g.ankle, p_.leg_radius);
  }
  for (double bx : {-0.5, 0.5})
    for (double by : {-0.5, 0.5})
      for (double bz : {-0.5, 0.5}) touch({bx * p_.trunk_length, by * p_.trunk_width, bz * p_.trunk_height}, 0.0);
  z += p_.hang ? 0.3 : 0.01;
  // A start partly on a terrain box is refused (docs/robots.md "Arena and terrain"): the footprint
  // is the trunk's half diagonal or the farthest foot, whichever is larger.
  double footprint = std::hypot(p_.trunk_length / 2, p_.trunk_width / 2);
  for (const LegGeometry& g : legs) {
    const auto q = at(0, g.foot);
    footprint = std::max(footprint, std::hypot(q[0] - p_.x0, q[1] - p_.y0) + p_.tarsus_radius);
  }
  m.terrain->CheckStart(p_.x0, p_.y0, footprint, "hexapod");

  const double segment_mass = p_.mass * (1 - p_.trunk_mass_fraction) / (2 * kLegs);
  const double tarsus_mass = segment_mass / 10;
  const detail::Material* body_material = p_.rubber_body ? &m.rubber : &m.plastic;
  m.trunk = m.world.Own(dBodyCreate(w));
  dMass tm;
  dMassSetBoxTotal(&tm, p_.mass * p_.trunk_mass_fraction, p_.trunk_length, p_.trunk_width, p_.trunk_height);
  dBodySetMass(m.trunk, &tm);
  const auto c0 = at(z, {0, 0, 0});
  dBodySetPosition(m.trunk, c0[0], c0[1], c0[2]);
  const auto ex = dir({1, 0, 0}), ey = dir({0, 1, 0}), ez = dir({0, 0, 1});
  const dMatrix3 rot = {ex[0], ey[0], ez[0], 0, ex[1], ey[1], ez[1], 0, ex[2], ey[2], ez[2], 0};
  dBodySetRotation(m.trunk, rot);
  dGeomID box = m.world.Own(dCreateBox(space, p_.trunk_length, p_.trunk_width, p_.trunk_height));
  dGeomSetBody(box, m.trunk);
  detail::OdeWorld::SetMaterial(box, body_material);
  if (p_.hang) {
    m.hang = m.world.Own(dJointCreateFixed(w, nullptr));
    dJointAttach(m.hang, m.trunk, nullptr);
    dJointSetFixed(m.hang);
  }

  const double half_leg = p_.leg_length / 2;
  for (int l = 0; l < kLegs; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const LegGeometry& g = legs[li];
    const double s = LegSide(l);
    m.thigh[li] = Capsule(m.world, space, segment_mass, p_.leg_radius, half_leg,
                          at(z, g.hip + 0.5 * half_leg * g.thigh_dir), dir(g.thigh_dir), body_material);
    m.shin[li] = Capsule(m.world, space, segment_mass, p_.leg_radius, half_leg,
                         at(z, g.knee + 0.5 * half_leg * g.shin_dir), dir(g.shin_dir), body_material);
    m.tarsus[li] = Capsule(m.world, space, tarsus_mass, p_.tarsus_radius, p_.tarsus_length,
                           at(z, g.ankle + 0.5 * p_.tarsus_length * g.tarsus_dir), dir(g.tarsus_dir), &m.rubber);
    // Hip: axis 1 fixed in the trunk (horizontal, normal to the leg's plane: up/down), axis 2
    // fixed in the thigh (vertical at rest: front/back), as in the reference simulator. Signs
    // make +angle mean "leg up" and "foot forward" on both sides.
    dJointID h = m.world.Own(dJointCreateUniversal(w, nullptr));
    dJointAttach(h, m.trunk, m.thigh[li]);
    const auto hip = at(z, g.hip);
    dJointSetUniversalAnchor(h, hip[0], hip[1], hip[2]);
    const auto a1 = dir(g.updown_axis), a2 = dir({0, 0, s});
    dJointSetUniversalAxis1(h, a1[0], a1[1], a1[2]);
    dJointSetUniversalAxis2(h, a2[0], a2[1], a2[2]);
    dJointSetUniversalParam(h, dParamLoStop, -p_.updown_limit * p_.stop_factor);
    dJointSetUniversalParam(h, dParamHiStop, p_.updown_limit * p_.stop_factor);
    dJointSetUniversalParam(h, dParamLoStop2, -p_.frontback_limit * p_.stop_factor);
    dJointSetUniversalParam(h, dParamHiStop2, p_.frontback_limit * p_.stop_factor);
    m.hip[li] = h;
    // Knee and ankle (tarsus joint): hinges normal to the leg's plane, like the up/down axis.
    auto hinge = [&](dBodyID b1, dBodyID b2, const Vec3& anchor, double limit) {
      dJointID j = m.world.Own(dJointCreateHinge(w, nullptr));
      dJointAttach(j, b1, b2);
      const auto pa = at(z, anchor), ax = dir(g.updown_axis);
      dJointSetHingeAnchor(j, pa[0], pa[1], pa[2]);
      dJointSetHingeAxis(j, ax[0], ax[1], ax[2]);
      dJointSetHingeParam(j, dParamLoStop, -limit);
      dJointSetHingeParam(j, dParamHiStop, limit);
      return j;
    };
    m.knee[li] = hinge(m.thigh[li], m.shin[li], g.knee, p_.knee_limit);
    m.ankle[li] = hinge(m.shin[li], m.tarsus[li], g.ankle, p_.tarsus_limit);
  }
}

HexapodWorld::~HexapodWorld() = default;

std::vector<std::string> HexapodWorld::SensorNames() const {
  static const char* legs[kLegs] = {"front_left",   "front_right", "middle_left",
                                    "middle_right", "rear_left",   "rear_right"};
  std::vector<std::string> v;
  for (const char* l : legs) {
    v.push_back(std::string(l) + "_updown");
    v.push_back(std::string(l) + "_frontback");
  }
  if (p_.sense_rates)
    for (int i = 0; i < 2 * kLegs; ++i) v.push_back(v[static_cast<std::size_t>(i)] + "_rate");
  return v;
}
std::vector<std::string> HexapodWorld::MotorNames() const {
  auto v = SensorNames();
  v.resize(2 * kLegs);
  for (auto& s : v) s = "servo_" + s;
  return v;
}

std::vector<StateGroup> HexapodWorld::StateGroups() const {
  return {{"pose", {"x", "y", "z", "qw", "qx", "qy", "qz"}, "m; unit quaternion"},
          {"world/velocity", {"vx", "vy", "vz", "v_forward"}, "m/s"}};
}

double HexapodWorld::HipAngle(int leg, int axis) const {
  dJointID h = impl_->hip[static_cast<std::size_t>(leg)];
  return axis == 0 ? dJointGetUniversalAngle1(h) : dJointGetUniversalAngle2(h);
}

double HexapodWorld::KneeAngle(int leg) const {
  return dJointGetHingeAngle(impl_->knee[static_cast<std::size_t>(leg)]);
}

std::array<double, 3> HexapodWorld::FootPosition(int leg) const {
  dVector3 p;
  dBodyGetRelPointPos(impl_->tarsus[static_cast<std::size_t>(leg)], 0, 0, p_.tarsus_length / 2 + p_.tarsus_radius, p);
  return {p[0], p[1], p[2]};
}

void HexapodWorld::Sense(Eigen::VectorXd& x) {
  for (int l = 0; l < kLegs; ++l) {
    x[2 * l] = HipAngle(l, 0) / p_.updown_limit + noise_.Next(2 * l, rng_);
    x[2 * l + 1] = HipAngle(l, 1) / p_.frontback_limit + noise_.Next(2 * l + 1, rng_);
  }
  if (!p_.sense_rates) return;
  for (int l = 0; l < kLegs; ++l) {
    dJointID h = impl_->hip[static_cast<std::size_t>(l)];
    x[12 + 2 * l] = dJointGetUniversalAngle1Rate(h) / p_.rate_scale + noise_.Next(12 + 2 * l, rng_);
    x[13 + 2 * l] = dJointGetUniversalAngle2Rate(h) / p_.rate_scale + noise_.Next(13 + 2 * l, rng_);
  }
}

void HexapodWorld::Act(const Eigen::VectorXd& y) {
  Impl& m = *impl_;
  const double dt = kControlPeriod / p_.substeps;
  // The upright operator (docs/robots.md "Hexapod"), evaluated once per control step.
  if (m.hang && p_.hang_time > 0 && static_cast<double>(m.steps) * kControlPeriod >= p_.hang_time) {
    dJointDisable(m.hang);  // the scaffolding is released; the trunk drops to the ground
    m.hang = nullptr;
  }
  ++m.steps;
  dVector3 righting{0, 0, 0};
  if (p_.upright_torque > 0 && !m.hang) {
    const dReal* R = dBodyGetRotation(m.trunk);  // row-major 3×4; column 2 = the trunk's up axis
    const double ux = R[2], uy = R[6], uz = R[10];
    const double tilt = std::acos(std::clamp(uz, -1.0, 1.0));
    const double release = p_.upright_angle / 2;
    if (tilt > p_.upright_angle || (m.righting && tilt > release)) {
      m.righting_gain = m.righting ? m.righting_gain * 1.01 : p_.upright_torque;
      m.righting = true;
      // up × z, normalised; upside down (up ≈ −z) any horizontal axis will do.
      double ax = uy, ay = -ux;
      const double n = std::hypot(ax, ay);
      if (n > 1e-9) {
        ax /= n;
        ay /= n;
      } else {
        ax = 1;
        ay = 0;
      }
      const double k = m.righting_gain * (tilt - release + 0.1);
      righting[0] = k * ax;
      righting[1] = k * ay;
    } else {
      m.righting = false;
    }
  }
  for (int step = 0; step < p_.substeps; ++step) {
    if (m.righting) dBodyAddTorque(m.trunk, righting[0], righting[1], righting[2]);
    // Every servo re-reads its joint each physics step.
    for (int l = 0; l < kLegs; ++l) {
      const auto li = static_cast<std::size_t>(l);
      const ServoCommand ud = Servo(y[2 * l], HipAngle(l, 0), -p_.updown_limit, p_.updown_limit, p_.servo_power,
                                    p_.servo_damping, p_.servo_velocity, dt);
      const ServoCommand fb = Servo(y[2 * l + 1], HipAngle(l, 1), -p_.frontback_limit, p_.frontback_limit,
                                    p_.servo_power, p_.servo_damping, p_.servo_velocity, dt);
      dJointSetUniversalParam(m.hip[li], dParamVel, ud.velocity);
      dJointSetUniversalParam(m.hip[li], dParamFMax, ud.max_torque);
      dJointSetUniversalParam(m.hip[li], dParamVel2, fb.velocity);
      dJointSetUniversalParam(m.hip[li], dParamFMax2, fb.max_torque);
      // Passive joints: damped springs held at 0, as explicit torques. (As ODE motors like the
      // reference's they would add 12 bounded rows to dWorldStep's LCP: 3.5× the step time.)
      const double knee = -p_.knee_stiffness * KneeAngle(l) - p_.knee_damping * dJointGetHingeAngleRate(m.knee[li]);
      dJointAddHingeTorque(m.knee[li], std::clamp(knee, -p_.knee_max_torque, p_.knee_max_torque));
      dJointAddHingeTorque(m.ankle[li], -p_.tarsus_stiffness * dJointGetHingeAngle(m.ankle[li]) -
                                            p_.tarsus_damping * dJointGetHingeAngleRate(m.ankle[li]));
    }
    m.world.Step(dt);
  }
}

void HexapodWorld::State(Eigen::VectorXd& s) const {
  const dReal* pos = dBodyGetPosition(impl_->trunk);
  const dReal* q = dBodyGetQuaternion(impl_->trunk);
  const dReal* v = dBodyGetLinearVel(impl_->trunk);
  const dReal* R = dBodyGetRotation(impl_->trunk);  // row-major 3×4; column 0 = forward axis
  double fx = R[0], fy = R[4];
  const double norm = std::hypot(fx, fy);
  double forward = 0.0;
  if (norm > 1e-9) forward = (v[0] * fx + v[1] * fy) / norm;
  s << pos[0], pos[1], pos[2], q[0], q[1], q[2], q[3], v[0], v[1], v[2], forward;
}

std::optional<WorldFault> HexapodWorld::Check() const {
  const dReal* pos = dBodyGetPosition(impl_->trunk);
  const dReal* v = dBodyGetLinearVel(impl_->trunk);
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(pos[i]) || !std::isfinite(v[i])) return WorldFault{"hexapod state is not finite"};
  for (dBodyID b : impl_->tarsus) {
    const dReal* bp = dBodyGetPosition(b);
    if (!std::isfinite(bp[0]) || !std::isfinite(bp[1]) || !std::isfinite(bp[2]))
      return WorldFault{"hexapod leg state is not finite"};
  }
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > p_.max_speed)
    return WorldFault{"hexapod speed exceeds max_speed"};
  if (!impl_->terrain->Inside(pos[0], pos[1], 1.0)) return WorldFault{"hexapod left the arena"};
  if (pos[2] < impl_->terrain->Height(pos[0], pos[1]) - 1.0) return WorldFault{"hexapod fell through the terrain"};
  return std::nullopt;
}

}  // namespace homeo::robots
