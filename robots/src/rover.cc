#include "homeo/robots/rover.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "ode_world.h"
#include "terrain.h"

namespace homeo::robots {

struct RoverWorld::Impl {
  // Outlive the world, whose geoms point to them.
  detail::Material plastic = detail::kPlastic, rubber = detail::Rubber(40.0);
  detail::OdeWorld world;  // owns every body, joint and geom below, the terrain's too
  std::unique_ptr<detail::Terrain> terrain;
  dBodyID body = nullptr;
  std::array<dBodyID, 4> wheels{};
  std::array<dJointID, 4> hinges{};
  int upside_down_steps = 0;  ///< consecutive control steps with the body's up axis below the horizon
};

RoverWorld::RoverWorld(const RoverParams& p, Rng& rng)
    : p_(p), rng_(rng), noise_(4, p.sensor_noise, p.sensor_noise_tau), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  dWorldID w = m.world.id();
  dWorldSetGravity(w, 0, 0, -9.81);
  dSpaceID space = m.world.space();

  m.terrain = std::make_unique<detail::Terrain>(m.world, p_.terrain);
  // Footprint: the capsule's half length, or a wheel's outer edge if that reaches further.
  m.terrain->CheckStart(
      p_.x0, p_.y0, std::max(p_.length / 2 + p_.radius, std::hypot(p_.length / 2, 0.30) + p_.wheel_radius), "rover");
  dMatrix3 r;

  // Body: capsule along x. Wheels: spheres on hinges about the body's y axis.
  const double cy = std::cos(p_.yaw0), sy = std::sin(p_.yaw0);
  auto world_of = [&](double bx, double by) {
    return std::array<double, 2>{p_.x0 + cy * bx - sy * by, p_.y0 + sy * bx + cy * by};
  };
  const double z0 = TerrainHeight(p_.x0, p_.y0) + p_.wheel_radius + 0.133 + 0.01;
  m.body = m.world.Own(dBodyCreate(w));
  dMass mass;
  dMassSetCapsuleTotal(&mass, p_.body_mass, 1, p_.radius, p_.length);
  dBodySetMass(m.body, &mass);
  dBodySetPosition(m.body, p_.x0, p_.y0, z0);
  dRFromAxisAndAngle(r, 0, 0, 1, p_.yaw0);
  dBodySetRotation(m.body, r);
  dGeomID cap = m.world.Own(dCreateCapsule(space, p_.radius, p_.length));
  dGeomSetBody(cap, m.body);
  dMatrix3 to_x;
  dRFromAxisAndAngle(to_x, 0, 1, 0, std::numbers::pi / 2);  // capsule axis z -> body x
  dGeomSetOffsetRotation(cap, to_x);
  detail::OdeWorld::SetMaterial(cap, &m.plastic);  // the body is plastic
  const double offsets[4][2] = {
      {p_.length / 2, 0.30}, {p_.length / 2, -0.30}, {-p_.length / 2, 0.30}, {-p_.length / 2, -0.30}};
  for (int i = 0; i < 4; ++i) {
    const auto xy = world_of(offsets[i][0], offsets[i][1]);
    const double zw = z0 - 0.133;
    dBodyID wb = m.world.Own(dBodyCreate(w));
    dMass wm;
    dMassSetSphereTotal(&wm, p_.wheel_mass, p_.wheel_radius);
    dBodySetMass(wb, &wm);
    dBodySetPosition(wb, xy[0], xy[1], zw);
    dBodySetRotation(wb, r);
    dGeomID g = m.world.Own(dCreateSphere(space, p_.wheel_radius));
    dGeomSetBody(g, wb);
    detail::OdeWorld::SetMaterial(g, &m.rubber);
    dJointID h = m.world.Own(dJointCreateHinge(w, nullptr));
    dJointAttach(h, wb, m.body);  // rate = wheel relative to body about the axle
    dJointSetHingeAnchor(h, xy[0], xy[1], zw);
    dJointSetHingeAxis(h, -sy, cy, 0);
    dJointSetHingeParam(h, dParamFMax, p_.max_torque);
    dJointSetHingeParam(h, dParamVel, 0.0);
    m.wheels[static_cast<std::size_t>(i)] = wb;
    m.hinges[static_cast<std::size_t>(i)] = h;
  }
  if (p_.roll0 != 0.0) {
    // Roll the assembled robot about the body's long axis through its centre (joints keep their
    // body-relative anchors and axes), then lift it so that nothing starts inside the floor.
    const double ax[3] = {cy, sy, 0.0};
    dMatrix3 roll;
    dRFromAxisAndAngle(roll, ax[0], ax[1], ax[2], p_.roll0);
    const dReal* c = dBodyGetPosition(m.body);
    const double cx = c[0], cyy = c[1], cz = c[2];
    std::vector<dBodyID> bodies = {m.body, m.wheels[0], m.wheels[1], m.wheels[2], m.wheels[3]};
    for (dBodyID b : bodies) {
      const dReal* bp = dBodyGetPosition(b);
      const double d[3] = {bp[0] - cx, bp[1] - cyy, bp[2] - cz};
      double rd[3];
      for (int i = 0; i < 3; ++i) rd[i] = roll[4 * i] * d[0] + roll[4 * i + 1] * d[1] + roll[4 * i + 2] * d[2];
      const dReal* br = dBodyGetRotation(b);
      dMatrix3 nr;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          nr[4 * i + j] = roll[4 * i] * br[j] + roll[4 * i + 1] * br[4 + j] + roll[4 * i + 2] * br[8 + j];
      nr[3] = nr[7] = nr[11] = 0;
      dBodySetRotation(b, nr);
      dBodySetPosition(b, cx + rd[0], cyy + rd[1], cz + rd[2] + p_.radius);
    }
  }
}

RoverWorld::~RoverWorld() = default;

std::vector<std::string> RoverWorld::SensorNames() const {
  return {"rate_front_left", "rate_front_right", "rate_rear_left", "rate_rear_right"};
}
std::vector<std::string> RoverWorld::MotorNames() const {
  return {"motor_front_left", "motor_front_right", "motor_rear_left", "motor_rear_right"};
}
std::vector<StateGroup> RoverWorld::StateGroups() const {
  return {{"pose", {"x", "y", "z", "qw", "qx", "qy", "qz"}, "m; unit quaternion"},
          {"world/velocity", {"vx", "vy"}, "m/s"}};
}

void RoverWorld::Sense(Eigen::VectorXd& x) {
  for (int i = 0; i < 4; ++i)
    x[i] =
        dJointGetHingeAngleRate(impl_->hinges[static_cast<std::size_t>(i)]) / p_.max_wheel_rate + noise_.Next(i, rng_);
}

void RoverWorld::Act(const Eigen::VectorXd& y) {
  for (int i = 0; i < 4; ++i)
    dJointSetHingeParam(impl_->hinges[static_cast<std::size_t>(i)], dParamVel,
                        std::clamp(y[i], -1.0, 1.0) * p_.max_wheel_rate);
  impl_->world.Step(kControlPeriod);
  const dReal* R = dBodyGetRotation(impl_->body);  // row-major; R[10]: world z of the body's up axis
  impl_->upside_down_steps = R[10] < 0.0 ? impl_->upside_down_steps + 1 : 0;
}

std::optional<std::string> RoverWorld::Ended() const {
  if (p_.end_upside_down && impl_->upside_down_steps >= kUpsideDownSteps) return std::string("upside down");
  return std::nullopt;
}

void RoverWorld::State(Eigen::VectorXd& s) const {
  const dReal* pos = dBodyGetPosition(impl_->body);
  const dReal* q = dBodyGetQuaternion(impl_->body);
  const dReal* v = dBodyGetLinearVel(impl_->body);
  s << pos[0], pos[1], pos[2], q[0], q[1], q[2], q[3], v[0], v[1];
}

std::optional<WorldFault> RoverWorld::Check() const {
  const dReal* pos = dBodyGetPosition(impl_->body);
  const dReal* v = dBodyGetLinearVel(impl_->body);
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(pos[i]) || !std::isfinite(v[i])) return WorldFault{"rover state is not finite"};
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > p_.max_speed)
    return WorldFault{"rover speed exceeds max_speed"};
  if (!impl_->terrain->Inside(pos[0], pos[1], 1.0)) return WorldFault{"rover left the arena"};
  if (pos[2] < TerrainHeight(pos[0], pos[1]) - 1.0) return WorldFault{"rover fell through the terrain"};
  return std::nullopt;
}

}  // namespace homeo::robots
