#include "homeo/robots/sphere.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "ode_world.h"
#include "terrain.h"

namespace homeo::robots {

struct SphereWorld::Impl {
  detail::Material plastic = detail::kPlastic;  // outlives the world, whose geoms point to it
  detail::OdeWorld world;                       // owns every body, joint and geom below, the terrain's too
  std::unique_ptr<detail::Terrain> terrain;
  dGeomID shell_geom = nullptr;
  dBodyID shell = nullptr;
  std::array<dBodyID, 3> masses{};
  std::array<dJointID, 3> sliders{};
  std::array<double, 3> integral{};    // PID integral term per servo
  std::array<double, 3> last_error{};  // the error of the previous control step (reference_pid)
  bool first_step = true;              // the reference PID outputs no force on its first call
};

SphereWorld::SphereWorld(const SphereParams& p, Rng& rng)
    : p_(p), rng_(rng), noise_(3, p.sensor_noise, p.sensor_noise_tau), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  dWorldID w = m.world.id();
  dWorldSetGravity(w, 0, 0, -9.81);
  dSpaceID space = m.world.space();
  m.world.set_max_contacts(1);
  m.terrain = std::make_unique<detail::Terrain>(m.world, p_.terrain);
  const double r = p_.diameter / 2;
  m.terrain->CheckStart(p_.x0, p_.y0, r, "sphere");
  m.shell = m.world.Own(dBodyCreate(w));
  dMass sm;
  dMassSetSphereTotal(&sm, p_.shell_mass, r);
  dBodySetMass(m.shell, &sm);
  const double z0 = m.terrain->Height(p_.x0, p_.y0) + r;
  dBodySetPosition(m.shell, p_.x0, p_.y0, z0);
  m.shell_geom = m.world.Own(dCreateSphere(space, r));
  dGeomSetBody(m.shell_geom, m.shell);
  detail::OdeWorld::SetMaterial(m.shell_geom, &m.plastic);
  const double stop = 1.3 * p_.travel * p_.diameter;
  for (int i = 0; i < 3; ++i) {
    dBodyID b = m.world.Own(dBodyCreate(w));
    dMass mm;
    dMassSetSphereTotal(&mm, p_.mass, 0.05 * p_.diameter);  // point-like
    dBodySetMass(b, &mm);
    dBodySetPosition(b, p_.x0, p_.y0, z0);
    dJointID j = m.world.Own(dJointCreateSlider(w, nullptr));
    // As the reference robot: body 1 is the shell, so the slider position is the shell relative
    // to the mass, and a positive command moves the mass towards the negative end of its axis.
    dJointAttach(j, m.shell, b);
    dJointSetSliderAxis(j, i == 0, i == 1, i == 2);
    dJointSetSliderParam(j, dParamLoStop, -stop);
    dJointSetSliderParam(j, dParamHiStop, stop);
    m.masses[static_cast<std::size_t>(i)] = b;
    m.sliders[static_cast<std::size_t>(i)] = j;
  }
}

SphereWorld::~SphereWorld() = default;

double SphereWorld::SliderPosition(int i) const {
  return dJointGetSliderPosition(impl_->sliders[static_cast<std::size_t>(i)]);
}

void SphereWorld::Sense(Eigen::VectorXd& x) {
  const dReal* R = dBodyGetRotation(impl_->shell);  // row-major 3×4
  for (int i = 0; i < 3; ++i) x[i] = R[8 + i] + noise_.Next(i, rng_);
}

void SphereWorld::Act(const Eigen::VectorXd& y) {
  // Servo per mass: PID on the slider position, force ≤ kp, no push beyond max_slider_speed.
  for (int i = 0; i < 3; ++i) {
    dJointID j = impl_->sliders[static_cast<std::size_t>(i)];
    const double target = std::clamp(y[i], -1.0, 1.0) * p_.travel * p_.diameter;
    const double pos = dJointGetSliderPosition(j), vel = dJointGetSliderPositionRate(j);
    const double err = target - pos;
    const auto ii = static_cast<std::size_t>(i);
    double& integ = impl_->integral[ii];
    double f = 0;
    if (p_.reference_pid) {
      // The reference's PID: I = Σ ki·e·Δt clipped to ±0.5, D = kd·(e − e_prev)/Δt clipped to
      // ±0.9, force = kp·(e + I + D); no force on the first call (it has no previous error).
      integ = std::clamp(integ + p_.ki * err * kControlPeriod, -0.5, 0.5);
      const double d = std::clamp(p_.kd * (err - impl_->last_error[ii]) / kControlPeriod, -0.9, 0.9);
      impl_->last_error[ii] = err;
      if (!impl_->first_step) f = std::clamp(p_.kp * (err + integ + d), -p_.kp, p_.kp);
    } else {
      integ = std::clamp(integ + err * kControlPeriod, -1.0, 1.0);
      // force = KP·(e + KI·∫e + KD·ė): the integral and derivative gains are relative to KP (with
      // an absolute KD = 0.1 the 1-kg masses ring almost undamped).
      f = std::clamp(p_.kp * (err + p_.ki * integ - p_.kd * vel), -p_.kp, p_.kp);
    }
    if ((vel > p_.max_slider_speed && f > 0) || (vel < -p_.max_slider_speed && f < 0)) f = 0;
    dJointAddSliderForce(j, f);
  }
  impl_->first_step = false;
  if (p_.spin_damping > 0) {
    const dReal* w = dBodyGetAngularVel(impl_->shell);
    if (std::abs(w[2]) > 0.2) dBodyAddTorque(impl_->shell, 0, 0, -p_.spin_damping * w[2]);
  }
  impl_->world.Step(kControlPeriod);
}

std::vector<StateGroup> SphereWorld::StateGroups() const {
  return {{"pose", {"x", "y", "z", "qw", "qx", "qy", "qz"}, "m; unit quaternion"},
          {"world/axis_rate", {"w1", "w2", "w3"}, "rad/s"}};
}

void SphereWorld::State(Eigen::VectorXd& s) const {
  const dReal* pos = dBodyGetPosition(impl_->shell);
  const dReal* q = dBodyGetQuaternion(impl_->shell);
  const dReal* w = dBodyGetAngularVel(impl_->shell);
  dVector3 wb;
  dBodyVectorFromWorld(impl_->shell, w[0], w[1], w[2], wb);  // rates about the mass axes
  s << pos[0], pos[1], pos[2], q[0], q[1], q[2], q[3], wb[0], wb[1], wb[2];
}

std::optional<WorldFault> SphereWorld::Check() const {
  const dReal* pos = dBodyGetPosition(impl_->shell);
  const dReal* v = dBodyGetLinearVel(impl_->shell);
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(pos[i]) || !std::isfinite(v[i])) return WorldFault{"sphere state is not finite"};
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > p_.max_speed)
    return WorldFault{"sphere speed exceeds max_speed"};
  if (!impl_->terrain->Inside(pos[0], pos[1], 1.0)) return WorldFault{"sphere left the arena"};
  if (pos[2] < impl_->terrain->Height(pos[0], pos[1])) return WorldFault{"sphere fell through the ground"};
  return std::nullopt;
}

}  // namespace homeo::robots
