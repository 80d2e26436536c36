#include "homeo/robots/wentelteefje.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "homeo/robots/hexapod.h"  // the Servo law
#include "ode_world.h"
#include "terrain.h"

namespace homeo::robots {

namespace {
constexpr int kBodies = 1 + WentelteefjeWorld::kSegments;  // head + segments
constexpr int kJoints = WentelteefjeWorld::kSpineJoints;
constexpr int kLegs = WentelteefjeWorld::kLegs;
constexpr double kHipClearance = 0.01;  // m between a leg's surface and its segment's (H)
}  // namespace

struct WentelteefjeWorld::Impl {
  // Outlive the world, whose geoms point to them.
  detail::Material plastic = detail::kPlastic, rubber = detail::Rubber(20.0);
  detail::OdeWorld world;  // owns every body, joint and geom below, the terrain's too
  std::unique_ptr<detail::Terrain> terrain;
  std::array<dBodyID, kBodies> body{};  // 0 head, 1–3 trunk, 4–6 tail
  std::array<dJointID, kJoints> spine{};
  std::array<dBodyID, kLegs> leg{};
  std::array<dJointID, kLegs> hip{};
  dJointID hang = nullptr;
  long steps = 0;     // control steps taken, for hang_time
  double roll = 0.0;  // rad, accumulated rotation of body 1 about its lateral axis, + head up and back
};

namespace {
using Vec3 = std::array<double, 3>;
Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }

int LegSegment(int l) { return 1 + l / 2; }  // front pair on trunk segment 1, middle on 2, rear on 3
double LegSide(int l) { return l % 2 == 0 ? 1.0 : -1.0; }

// Body-local layout (forward, left, up), origin at the centre of the middle trunk segment (body 2),
// the spine along the forward axis (docs/robots.md "Wentelteefje").
double SegmentX(const WentelteefjeParams& p, int i) { return (2 - i) * p.segment_length; }  // i = 1..6
double JointX(const WentelteefjeParams& p, int k) { return (1.5 - k) * p.segment_length; }  // k = 0..5
double HeadX(const WentelteefjeParams& p) { return JointX(p, 0) + p.neck_gap + p.head_radius; }
double SegmentRadius(const WentelteefjeParams& p, int i) {
  return i <= 3 ? p.segment_radius : p.segment_radius * std::pow(p.tail_taper, i - 3);
}
double HipY(const WentelteefjeParams& p) { return p.segment_radius + p.leg_radius + kHipClearance; }

const char* const kJointNames[kJoints] = {"neck", "trunk1", "trunk2", "trunk_tail", "tail1", "tail2"};
const char* const kLegNames[kLegs] = {"front_left",   "front_right", "middle_left",
                                      "middle_right", "rear_left",   "rear_right"};
}  // namespace

WentelteefjeWorld::WentelteefjeWorld(const WentelteefjeParams& p, Rng& rng)
    : p_(p), rng_(rng), noise_(Channels(p), p.sensor_noise, p.sensor_noise_tau), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  dWorldID w = m.world.id();
  dWorldSetGravity(w, 0, 0, -p_.gravity);
  dSpaceID space = m.world.space();
  m.terrain = std::make_unique<detail::Terrain>(m.world, p_.terrain);
  m.world.set_max_contacts(p_.max_contacts);

  const double cy = std::cos(p_.yaw0), sy = std::sin(p_.yaw0);
  auto dir = [&](const Vec3& b) { return Vec3{cy * b[0] - sy * b[1], sy * b[0] + cy * b[1], b[2]}; };
  auto at = [&](double z, const Vec3& b) { return Vec3{p_.x0, p_.y0, z} + dir(b); };
  const double L = p_.segment_length;

  // Start height of the spine: the lowest point (a foot, a segment, the head) just touches the
  // terrain under it, 0.01 m of air (0.3 m when hanging).
  double z = -1e9;
  double footprint = 0.0;
  auto touch = [&](const Vec3& b, double radius) {
    const auto q = at(0, b);
    z = std::max(z, m.terrain->Height(q[0], q[1]) - q[2] + radius);
    footprint = std::max(footprint, std::hypot(q[0] - p_.x0, q[1] - p_.y0) + radius);
  };
  for (int i = 1; i <= kSegments; ++i) {
    const double r = SegmentRadius(p_, i), half = std::max(L / 2 - r, 0.0);
    touch({SegmentX(p_, i) + half, 0, 0}, r);
    touch({SegmentX(p_, i) - half, 0, 0}, r);
  }
  touch({HeadX(p_), 0, 0}, p_.head_radius);
  for (int l = 0; l < kLegs; ++l)
    touch({SegmentX(p_, LegSegment(l)), LegSide(l) * HipY(p_), -p_.leg_length}, p_.leg_radius);
  z += p_.hang ? 0.3 : 0.01;
  m.terrain->CheckStart(p_.x0, p_.y0, footprint, "wentelteefje");

  // The head, then the segments front to back: rubber(20) like the hexapod's parts. Each body's
  // frame is the trunk's (forward, left, up), so that "pose" reads like the hexapod's; a segment's
  // capsule lies along its forward axis (ODE capsules lie along z: a geom offset turns it).
  const Vec3 ex = dir({1, 0, 0}), ey = dir({0, 1, 0}), ez = dir({0, 0, 1});
  const dMatrix3 frame = {ex[0], ey[0], ez[0], 0, ex[1], ey[1], ez[1], 0, ex[2], ey[2], ez[2], 0};
  dMatrix3 along_x;
  dRFromAxisAndAngle(along_x, 0, 1, 0, std::numbers::pi / 2);  // geom z → body x
  {
    dBodyID b = m.world.Own(dBodyCreate(w));
    dMass mass;
    dMassSetSphereTotal(&mass, p_.head_mass, p_.head_radius);
    dBodySetMass(b, &mass);
    const auto c = at(z, {HeadX(p_), 0, 0});
    dBodySetPosition(b, c[0], c[1], c[2]);
    dBodySetRotation(b, frame);
    dGeomID g = m.world.Own(dCreateSphere(space, p_.head_radius));
    dGeomSetBody(g, b);
    detail::OdeWorld::SetMaterial(g, &m.rubber);
    m.body[0] = b;
  }
  for (int i = 1; i <= kSegments; ++i) {
    const double r = SegmentRadius(p_, i), len = std::max(L - 2 * r, 0.01);
    const double mass_i = p_.segment_mass * (r / p_.segment_radius) * (r / p_.segment_radius);
    dBodyID b = m.world.Own(dBodyCreate(w));
    dMass mass;
    dMassSetCapsuleTotal(&mass, mass_i, 1, r, len);  // along the body's x (forward) axis
    dBodySetMass(b, &mass);
    const auto c = at(z, {SegmentX(p_, i), 0, 0});
    dBodySetPosition(b, c[0], c[1], c[2]);
    dBodySetRotation(b, frame);
    dGeomID g = m.world.Own(dCreateCapsule(space, r, len));
    dGeomSetBody(g, b);
    dGeomSetOffsetRotation(g, along_x);
    detail::OdeWorld::SetMaterial(g, &m.rubber);
    m.body[static_cast<std::size_t>(i)] = b;
  }
  if (p_.hang) {
    m.hang = m.world.Own(dJointCreateFixed(w, nullptr));
    dJointAttach(m.hang, m.body[2], nullptr);
    dJointSetFixed(m.hang);
  }
  // Spine joint k: a universal joint between body k (front) and body k + 1 (rear). Axis 1, fixed
  // in the front body, is lateral (pitch); axis 2, fixed in the rear body, is its up axis (yaw).
  // ODE's angle rate is axis·(ω_front − ω_rear): axis 1 points right so that + means the rear
  // body turned up (the back bending hollow), axis 2 up so that + means the front turned left.
  const Vec3 right = dir({0, -1, 0}), up = dir({0, 0, 1});
  for (int k = 0; k < kJoints; ++k) {
    const auto ki = static_cast<std::size_t>(k);
    dJointID j = m.world.Own(dJointCreateUniversal(w, nullptr));
    dJointAttach(j, m.body[ki], m.body[ki + 1]);
    const auto a = at(z, {JointX(p_, k), 0, 0});
    dJointSetUniversalAnchor(j, a[0], a[1], a[2]);
    // Axis 2 first: ODE's default axis 2 is parallel to axis 1 here (a zero-vector warning).
    dJointSetUniversalAxis2(j, up[0], up[1], up[2]);
    dJointSetUniversalAxis1(j, right[0], right[1], right[2]);
    dJointSetUniversalParam(j, dParamLoStop, -p_.pitch_limit * p_.stop_factor);
    dJointSetUniversalParam(j, dParamHiStop, p_.pitch_limit * p_.stop_factor);
    dJointSetUniversalParam(j, dParamLoStop2, -p_.yaw_limit * p_.stop_factor);
    dJointSetUniversalParam(j, dParamHiStop2, p_.yaw_limit * p_.stop_factor);
    m.spine[ki] = j;
  }
  // Legs: a capsule hanging straight down from a hip beside its trunk segment.
  for (int l = 0; l < kLegs; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const double s = LegSide(l);
    const Vec3 hip_local{SegmentX(p_, LegSegment(l)), s * HipY(p_), 0};
    dBodyID b = m.world.Own(dBodyCreate(w));
    dMass mass;
    dMassSetCapsuleTotal(&mass, p_.leg_mass, 3, p_.leg_radius, p_.leg_length);
    dBodySetMass(b, &mass);
    const auto c = at(z, hip_local + Vec3{0, 0, -p_.leg_length / 2});
    dBodySetPosition(b, c[0], c[1], c[2]);
    dBodySetRotation(b, frame);  // the capsule along z: hanging down
    dGeomID g = m.world.Own(dCreateCapsule(space, p_.leg_radius, p_.leg_length));
    dGeomSetBody(g, b);
    detail::OdeWorld::SetMaterial(g, &m.rubber);
    m.leg[li] = b;
    const auto h = at(z, hip_local);
    dBodyID seg = m.body[static_cast<std::size_t>(LegSegment(l))];
    if (p_.RotatingLegs()) {
      // Rate = axis·(ω_segment − ω_leg): the axis points right so that + turns the leg about the
      // left axis, like a wheel rolling forward (the foot moves backwards at the bottom).
      dJointID j = m.world.Own(dJointCreateHinge(w, nullptr));
      dJointAttach(j, seg, b);
      dJointSetHingeAnchor(j, h[0], h[1], h[2]);
      dJointSetHingeAxis(j, right[0], right[1], right[2]);
      m.hip[li] = j;
    } else {
      // Axis 1 in the segment, lateral: + swings the foot forward; axis 2 in the leg, forward at
      // rest: + lifts the foot outwards.
      dJointID j = m.world.Own(dJointCreateUniversal(w, nullptr));
      dJointAttach(j, seg, b);
      dJointSetUniversalAnchor(j, h[0], h[1], h[2]);
      const Vec3 left = dir({0, 1, 0}), out = dir({-s, 0, 0});
      // ODE's default axes (x, y) are parallel to one of these whichever is set first (a
      // zero-vector warning): axis 1 goes to the up axis on the way.
      dJointSetUniversalAxis1(j, up[0], up[1], up[2]);
      dJointSetUniversalAxis2(j, out[0], out[1], out[2]);
      dJointSetUniversalAxis1(j, left[0], left[1], left[2]);
      dJointSetUniversalParam(j, dParamLoStop, -p_.leg_swing_limit * p_.stop_factor);
      dJointSetUniversalParam(j, dParamHiStop, p_.leg_swing_limit * p_.stop_factor);
      dJointSetUniversalParam(j, dParamLoStop2, -p_.leg_lift_limit * p_.stop_factor);
      dJointSetUniversalParam(j, dParamHiStop2, p_.leg_lift_limit * p_.stop_factor);
      m.hip[li] = j;
    }
  }
}

WentelteefjeWorld::~WentelteefjeWorld() = default;

std::vector<std::string> WentelteefjeWorld::SensorNames() const {
  std::vector<std::string> v;
  for (const char* j : kJointNames) {
    v.push_back(std::string(j) + "_pitch");
    v.push_back(std::string(j) + "_yaw");
  }
  for (const char* l : kLegNames) {
    if (p_.RotatingLegs()) {
      v.push_back(std::string(l) + "_leg_" + p_.leg_sensor);
    } else {
      v.push_back(std::string(l) + "_swing");
      v.push_back(std::string(l) + "_lift");
    }
  }
  return v;
}

std::vector<std::string> WentelteefjeWorld::MotorNames() const {
  std::vector<std::string> v;
  for (const char* j : kJointNames) {
    v.push_back(std::string("servo_") + j + "_pitch");
    v.push_back(std::string("servo_") + j + "_yaw");
  }
  for (const char* l : kLegNames) {
    if (p_.RotatingLegs()) {
      v.push_back(std::string("motor_") + l + "_leg");
    } else {
      v.push_back(std::string("servo_") + l + "_swing");
      v.push_back(std::string("servo_") + l + "_lift");
    }
  }
  return v;
}

std::vector<StateGroup> WentelteefjeWorld::StateGroups() const {
  return {{"pose", {"x", "y", "z", "qw", "qx", "qy", "qz"}, "m; unit quaternion"},
          {"world/com", {"x", "y", "z", "vx", "vy", "vz", "speed"}, "m; m/s"},
          {"world/roll", {"turns"}, "turns"}};
}

double WentelteefjeWorld::SpineAngle(int joint, int axis) const {
  dJointID j = impl_->spine[static_cast<std::size_t>(joint)];
  return axis == 0 ? dJointGetUniversalAngle1(j) : dJointGetUniversalAngle2(j);
}

double WentelteefjeWorld::LegAngle(int leg, int axis) const {
  dJointID j = impl_->hip[static_cast<std::size_t>(leg)];
  if (p_.RotatingLegs()) return dJointGetHingeAngle(j);
  return axis == 0 ? dJointGetUniversalAngle1(j) : dJointGetUniversalAngle2(j);
}

double WentelteefjeWorld::LegRate(int leg) const {
  dJointID j = impl_->hip[static_cast<std::size_t>(leg)];
  return p_.RotatingLegs() ? dJointGetHingeAngleRate(j) : dJointGetUniversalAngle1Rate(j);
}

double WentelteefjeWorld::Roll() const { return impl_->roll; }

bool WentelteefjeWorld::Hanging() const { return impl_->hang != nullptr; }

std::array<double, 3> WentelteefjeWorld::CentreOfMass() const {
  double total = 0;
  std::array<double, 3> c{0, 0, 0};
  auto add = [&](dBodyID b) {
    dMass mass;
    dBodyGetMass(b, &mass);
    const dReal* q = dBodyGetPosition(b);
    for (int i = 0; i < 3; ++i) c[static_cast<std::size_t>(i)] += mass.mass * q[i];
    total += mass.mass;
  };
  for (dBodyID b : impl_->body) add(b);
  for (dBodyID b : impl_->leg) add(b);
  for (double& v : c) v /= total;
  return c;
}

std::array<double, 3> WentelteefjeWorld::CentreOfMassVelocity() const {
  double total = 0;
  std::array<double, 3> c{0, 0, 0};
  auto add = [&](dBodyID b) {
    dMass mass;
    dBodyGetMass(b, &mass);
    const dReal* v = dBodyGetLinearVel(b);
    for (int i = 0; i < 3; ++i) c[static_cast<std::size_t>(i)] += mass.mass * v[i];
    total += mass.mass;
  };
  for (dBodyID b : impl_->body) add(b);
  for (dBodyID b : impl_->leg) add(b);
  for (double& v : c) v /= total;
  return c;
}

void WentelteefjeWorld::Sense(Eigen::VectorXd& x) {
  for (int k = 0; k < kJoints; ++k) {
    x[2 * k] = SpineAngle(k, 0) / p_.pitch_limit + noise_.Next(2 * k, rng_);
    x[2 * k + 1] = SpineAngle(k, 1) / p_.yaw_limit + noise_.Next(2 * k + 1, rng_);
  }
  const int o = 2 * kJoints;
  for (int l = 0; l < kLegs; ++l) {
    if (p_.RotatingLegs()) {
      double v;
      if (p_.leg_sensor == "rate")
        v = LegRate(l) / p_.leg_speed;
      else if (p_.leg_sensor == "sin")
        v = std::sin(LegAngle(l));
      else
        v = LegAngle(l) / std::numbers::pi;
      x[o + l] = v + noise_.Next(o + l, rng_);
    } else {
      x[o + 2 * l] = LegAngle(l, 0) / p_.leg_swing_limit + noise_.Next(o + 2 * l, rng_);
      x[o + 2 * l + 1] = LegAngle(l, 1) / p_.leg_lift_limit + noise_.Next(o + 2 * l + 1, rng_);
    }
  }
}

void WentelteefjeWorld::Act(const Eigen::VectorXd& y) {
  Impl& m = *impl_;
  const double dt = kControlPeriod / p_.substeps;
  if (m.hang && p_.hang_time > 0 && static_cast<double>(m.steps) * kControlPeriod >= p_.hang_time) {
    dJointDisable(m.hang);  // the scaffolding is released; the body drops to the ground
    m.hang = nullptr;
  }
  ++m.steps;
  const int o = 2 * kJoints;
  if (p_.RotatingLegs())
    for (int l = 0; l < kLegs; ++l) {
      const auto li = static_cast<std::size_t>(l);
      dJointSetHingeParam(m.hip[li], dParamVel, std::clamp(y[o + l], -1.0, 1.0) * p_.leg_speed);
      dJointSetHingeParam(m.hip[li], dParamFMax, p_.leg_torque);
    }
  for (int step = 0; step < p_.substeps; ++step) {
    // Every servo re-reads its joint each physics step.
    for (int k = 0; k < kJoints; ++k) {
      const auto ki = static_cast<std::size_t>(k);
      const ServoCommand pitch = Servo(y[2 * k], SpineAngle(k, 0), -p_.pitch_limit, p_.pitch_limit, p_.servo_power,
                                       p_.servo_damping, p_.servo_velocity, dt);
      const ServoCommand yaw = Servo(y[2 * k + 1], SpineAngle(k, 1), -p_.yaw_limit, p_.yaw_limit, p_.servo_power,
                                     p_.servo_damping, p_.servo_velocity, dt);
      dJointSetUniversalParam(m.spine[ki], dParamVel, pitch.velocity);
      dJointSetUniversalParam(m.spine[ki], dParamFMax, pitch.max_torque);
      dJointSetUniversalParam(m.spine[ki], dParamVel2, yaw.velocity);
      dJointSetUniversalParam(m.spine[ki], dParamFMax2, yaw.max_torque);
    }
    if (!p_.RotatingLegs())
      for (int l = 0; l < kLegs; ++l) {
        const auto li = static_cast<std::size_t>(l);
        const ServoCommand swing = Servo(y[o + 2 * l], LegAngle(l, 0), -p_.leg_swing_limit, p_.leg_swing_limit,
                                         p_.leg_servo_power, p_.servo_damping, p_.servo_velocity, dt);
        const ServoCommand lift = Servo(y[o + 2 * l + 1], LegAngle(l, 1), -p_.leg_lift_limit, p_.leg_lift_limit,
                                        p_.leg_servo_power, p_.servo_damping, p_.servo_velocity, dt);
        dJointSetUniversalParam(m.hip[li], dParamVel, swing.velocity);
        dJointSetUniversalParam(m.hip[li], dParamFMax, swing.max_torque);
        dJointSetUniversalParam(m.hip[li], dParamVel2, lift.velocity);
        dJointSetUniversalParam(m.hip[li], dParamFMax2, lift.max_torque);
      }
    m.world.Step(dt);
    // The roll: body 1's angular velocity about the horizontal part of its lateral axis (joint
    // 1's axis 1, fixed in body 1 and pointing right: + is head up and back), integrated over the
    // step. Only the horizontal part: a body lying on its side and spinning about the vertical
    // does not roll.
    dVector3 a;
    dJointGetUniversalAxis1(m.spine[1], a);
    const dReal* wv = dBodyGetAngularVel(m.body[1]);
    m.roll += dt * (wv[0] * a[0] + wv[1] * a[1]);
  }
}

void WentelteefjeWorld::State(Eigen::VectorXd& s) const {
  const dReal* pos = dBodyGetPosition(impl_->body[2]);
  const dReal* q = dBodyGetQuaternion(impl_->body[2]);
  const auto c = CentreOfMass();
  const auto v = CentreOfMassVelocity();
  s << pos[0], pos[1], pos[2], q[0], q[1], q[2], q[3], c[0], c[1], c[2], v[0], v[1], v[2], std::hypot(v[0], v[1]),
      impl_->roll / (2 * std::numbers::pi);
}

std::optional<WorldFault> WentelteefjeWorld::Check() const {
  auto finite = [](dBodyID b) {
    const dReal* q = dBodyGetPosition(b);
    const dReal* v = dBodyGetLinearVel(b);
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(q[i]) || !std::isfinite(v[i])) return false;
    return true;
  };
  for (dBodyID b : impl_->body)
    if (!finite(b)) return WorldFault{"wentelteefje state is not finite"};
  for (dBodyID b : impl_->leg)
    if (!finite(b)) return WorldFault{"wentelteefje leg state is not finite"};
  const auto v = CentreOfMassVelocity();
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > p_.max_speed)
    return WorldFault{"wentelteefje speed exceeds max_speed"};
  const auto c = CentreOfMass();
  if (!impl_->terrain->Inside(c[0], c[1], 1.0)) return WorldFault{"wentelteefje left the arena"};
  if (c[2] < impl_->terrain->Height(c[0], c[1]) - 1.0) return WorldFault{"wentelteefje fell through the terrain"};
  return std::nullopt;
}

}  // namespace homeo::robots
