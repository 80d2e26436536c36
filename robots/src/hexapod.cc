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
constexpr double kThighSlope = std::numbers::pi / 4;  // thigh points outwards, 45° down
constexpr double kTarsusRadius = 0.03;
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
};

namespace {
// Leg l: x offset along the trunk (front, middle, rear) and side (+1 left, −1 right).
double LegX(const HexapodParams& p, int l) { return (0.4 - 0.4 * (l / 2)) * p.trunk_length; }
double LegSide(int l) { return l % 2 == 0 ? 1.0 : -1.0; }

// A capsule body of length len along world direction d, centred at c (owned by `world`).
dBodyID Capsule(detail::OdeWorld& world, dSpaceID space, double mass, double radius, double len,
                const std::array<double, 3>& c, const std::array<double, 3>& d, const detail::Material* mat) {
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

HexapodWorld::HexapodWorld(const HexapodParams& p, Rng& rng) : p_(p), rng_(rng), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  dWorldID w = m.world.id();
  dWorldSetGravity(w, 0, 0, -p_.gravity);
  dSpaceID space = m.world.space();
  m.world.set_max_contacts(3);
  m.terrain = std::make_unique<detail::Terrain>(m.world, p_.terrain);

  const double cy = std::cos(p_.yaw0), sy = std::sin(p_.yaw0);
  // Trunk-local (forward, left, up) offset to world, relative to the trunk centre at height z.
  auto at = [&](double z, double bx, double by, double bz) {
    return std::array<double, 3>{p_.x0 + cy * bx - sy * by, p_.y0 + sy * bx + cy * by, z + bz};
  };
  auto dir = [&](double bx, double by, double bz) {
    return std::array<double, 3>{cy * bx - sy * by, sy * bx + cy * by, bz};
  };
  const double half_leg = p_.leg_length / 2;
  const double drop = half_leg * std::sin(kThighSlope) + half_leg + p_.tarsus_length + kTarsusRadius;
  const double reach = p_.trunk_width / 2 + half_leg * std::cos(kThighSlope);
  double ground = -1e9;  // highest terrain under a foot
  for (int l = 0; l < kLegs; ++l) {
    const auto f = at(0, LegX(p_, l), LegSide(l) * reach, 0);
    ground = std::max(ground, m.terrain->Height(f[0], f[1]));
  }
  const double z = ground + drop + (p_.hang ? 0.3 : 0.01);

  const double leg_mass = p_.mass * (1 - p_.trunk_mass_fraction) / kLegs;
  const double tarsus_mass = leg_mass / 10, segment_mass = (leg_mass - tarsus_mass) / 2;
  m.trunk = m.world.Own(dBodyCreate(w));
  dMass tm;
  dMassSetBoxTotal(&tm, p_.mass * p_.trunk_mass_fraction, p_.trunk_length, p_.trunk_width, p_.trunk_height);
  dBodySetMass(m.trunk, &tm);
  const auto c0 = at(z, 0, 0, 0);
  dBodySetPosition(m.trunk, c0[0], c0[1], c0[2]);
  dMatrix3 yaw;
  dRFromAxisAndAngle(yaw, 0, 0, 1, p_.yaw0);
  dBodySetRotation(m.trunk, yaw);
  dGeomID box = m.world.Own(dCreateBox(space, p_.trunk_length, p_.trunk_width, p_.trunk_height));
  dGeomSetBody(box, m.trunk);
  detail::OdeWorld::SetMaterial(box, &m.plastic);
  if (p_.hang) {
    m.hang = m.world.Own(dJointCreateFixed(w, nullptr));
    dJointAttach(m.hang, m.trunk, nullptr);
    dJointSetFixed(m.hang);
  }

  for (int l = 0; l < kLegs; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const double s = LegSide(l), lx = LegX(p_, l);
    const double c = std::cos(kThighSlope), sn = std::sin(kThighSlope);
    const auto hip = at(z, lx, s * p_.trunk_width / 2, 0);
    const auto knee = at(z, lx, s * reach, -half_leg * sn);
    const auto ankle = at(z, lx, s * reach, -half_leg * sn - half_leg);
    m.thigh[li] = Capsule(m.world, space, segment_mass, p_.leg_radius, half_leg,
                          at(z, lx, s * (p_.trunk_width / 2 + half_leg * c / 2), -half_leg * sn / 2),
                          dir(0, s * c, -sn), &m.plastic);
    m.shin[li] = Capsule(m.world, space, segment_mass, p_.leg_radius, half_leg,
                         at(z, lx, s * reach, -half_leg * sn - half_leg / 2), dir(0, 0, -1), &m.plastic);
    m.tarsus[li] =
        Capsule(m.world, space, tarsus_mass, kTarsusRadius, p_.tarsus_length,
                at(z, lx, s * reach, -half_leg * sn - half_leg - p_.tarsus_length / 2), dir(0, 0, -1), &m.rubber);
    // Hip: axis 1 fixed in the trunk (vertical: front/back swing), axis 2 fixed in the thigh
    // (along the trunk: up/down). Signs make +angle mean "foot forward" and "leg up" on both sides.
    dJointID h = m.world.Own(dJointCreateUniversal(w, nullptr));
    dJointAttach(h, m.trunk, m.thigh[li]);
    dJointSetUniversalAnchor(h, hip[0], hip[1], hip[2]);
    const auto a1 = dir(0, 0, s), a2 = dir(-s, 0, 0);
    dJointSetUniversalAxis1(h, a1[0], a1[1], a1[2]);
    dJointSetUniversalAxis2(h, a2[0], a2[1], a2[2]);
    dJointSetUniversalParam(h, dParamLoStop, -p_.frontback_limit - 0.15);
    dJointSetUniversalParam(h, dParamHiStop, p_.frontback_limit + 0.15);
    dJointSetUniversalParam(h, dParamLoStop2, -p_.updown_limit - 0.15);
    dJointSetUniversalParam(h, dParamHiStop2, p_.updown_limit + 0.15);
    m.hip[li] = h;
    // Knee: bends in the leg's plane. Ankle (tarsus): bends forwards/backwards.
    auto hinge = [&](dBodyID b1, dBodyID b2, const std::array<double, 3>& at, const std::array<double, 3>& axis,
                     double limit) {
      dJointID j = m.world.Own(dJointCreateHinge(w, nullptr));
      dJointAttach(j, b1, b2);
      dJointSetHingeAnchor(j, at[0], at[1], at[2]);
      dJointSetHingeAxis(j, axis[0], axis[1], axis[2]);
      dJointSetHingeParam(j, dParamLoStop, -limit);
      dJointSetHingeParam(j, dParamHiStop, limit);
      return j;
    };
    m.knee[li] = hinge(m.thigh[li], m.shin[li], knee, dir(1, 0, 0), p_.knee_limit);
    m.ankle[li] = hinge(m.shin[li], m.tarsus[li], ankle, dir(0, 1, 0), p_.tarsus_limit);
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
  return v;
}
std::vector<std::string> HexapodWorld::MotorNames() const {
  auto v = SensorNames();
  for (auto& s : v) s = "servo_" + s;
  return v;
}

std::vector<StateGroup> HexapodWorld::StateGroups() const {
  return {{"pose", {"x", "y", "z", "qw", "qx", "qy", "qz"}, "m; unit quaternion"},
          {"world/velocity", {"vx", "vy", "vz", "v_forward"}, "m/s"}};
}

double HexapodWorld::HipAngle(int leg, int axis) const {
  dJointID h = impl_->hip[static_cast<std::size_t>(leg)];
  return axis == 0 ? dJointGetUniversalAngle2(h) : dJointGetUniversalAngle1(h);
}

double HexapodWorld::KneeAngle(int leg) const {
  return dJointGetHingeAngle(impl_->knee[static_cast<std::size_t>(leg)]);
}

std::array<double, 3> HexapodWorld::FootPosition(int leg) const {
  dVector3 p;
  dBodyGetRelPointPos(impl_->tarsus[static_cast<std::size_t>(leg)], 0, 0, p_.tarsus_length / 2 + kTarsusRadius, p);
  return {p[0], p[1], p[2]};
}

void HexapodWorld::Sense(Eigen::VectorXd& x) {
  for (int l = 0; l < kLegs; ++l) {
    x[2 * l] = HipAngle(l, 0) / p_.updown_limit + rng_.Uniform(-p_.sensor_noise, p_.sensor_noise);
    x[2 * l + 1] = HipAngle(l, 1) / p_.frontback_limit + rng_.Uniform(-p_.sensor_noise, p_.sensor_noise);
  }
}

void HexapodWorld::Act(const Eigen::VectorXd& y) {
  Impl& m = *impl_;
  const double dt = kControlPeriod / p_.substeps;
  for (int step = 0; step < p_.substeps; ++step) {
    // Every servo re-reads its joint each physics step.
    for (int l = 0; l < kLegs; ++l) {
      const auto li = static_cast<std::size_t>(l);
      const ServoCommand ud = Servo(y[2 * l], HipAngle(l, 0), -p_.updown_limit, p_.updown_limit, p_.servo_power,
                                    p_.servo_damping, p_.servo_velocity, dt);
      const ServoCommand fb = Servo(y[2 * l + 1], HipAngle(l, 1), -p_.frontback_limit, p_.frontback_limit,
                                    p_.servo_power, p_.servo_damping, p_.servo_velocity, dt);
      dJointSetUniversalParam(m.hip[li], dParamVel, fb.velocity);
      dJointSetUniversalParam(m.hip[li], dParamFMax, fb.max_torque);
      dJointSetUniversalParam(m.hip[li], dParamVel2, ud.velocity);
      dJointSetUniversalParam(m.hip[li], dParamFMax2, ud.max_torque);
      // Passive joints: damped springs held at 0, as explicit torques. (As ODE motors like the
      // reference's they would add 12 bounded rows to dWorldStep's LCP: 3.5× the step time.)
      dJointAddHingeTorque(m.knee[li],
                           -p_.knee_stiffness * KneeAngle(l) - p_.knee_damping * dJointGetHingeAngleRate(m.knee[li]));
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
