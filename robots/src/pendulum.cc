#include "homeo/robots/pendulum.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ode_world.h"

namespace homeo::robots {

struct PendulumWorld::Impl {
  detail::OdeWorld world;  // owns the bob and the hinge
  dBodyID bob = nullptr;
  dJointID hinge = nullptr;
};

PendulumWorld::PendulumWorld(const PendulumParams& p, Rng& rng)
    : p_(p),
      rng_(rng),
      noise_(3, p.sensor_noise, p.sensor_noise_tau),
      servo_(p.motor == "servo"),
      impl_(std::make_unique<Impl>()) {
  dWorldID w = impl_->world.id();
  dWorldSetGravity(w, 0, 0, -p_.gravity);
  impl_->bob = impl_->world.Own(dBodyCreate(w));
  dMass mass;
  // A small sphere approximates the point mass: I = m l² (1 + 0.4 (r/l)²) about the pivot.
  dMassSetSphereTotal(&mass, p_.mass, 0.02 * p_.length);
  dBodySetMass(impl_->bob, &mass);
  const double s = std::sin(p_.theta0), c = std::cos(p_.theta0);
  dBodySetPosition(impl_->bob, p_.length * s, 0, p_.length * c);
  // Rotation about +y by θ0 so the body frame follows the arm.
  dMatrix3 r;
  dRFromAxisAndAngle(r, 0, 1, 0, p_.theta0);
  dBodySetRotation(impl_->bob, r);
  // Tangential velocity for ω0 about +y at radius l: v = ω × r.
  dBodySetLinearVel(impl_->bob, p_.omega0 * p_.length * c, 0, -p_.omega0 * p_.length * s);
  dBodySetAngularVel(impl_->bob, 0, p_.omega0, 0);
  impl_->hinge = impl_->world.Own(dJointCreateHinge(w, nullptr));
  dJointAttach(impl_->hinge, impl_->bob, nullptr);
  dJointSetHingeAnchor(impl_->hinge, 0, 0, 0);
  dJointSetHingeAxis(impl_->hinge, 0, 1, 0);
}

PendulumWorld::~PendulumWorld() = default;

double PendulumWorld::Theta() const {
  const dReal* pos = dBodyGetPosition(impl_->bob);
  return std::atan2(pos[0], pos[2]);
}

double PendulumWorld::Omega() const { return dBodyGetAngularVel(impl_->bob)[1]; }

void PendulumWorld::Sense(Eigen::VectorXd& x) {
  const double th = Theta();
  x[0] = std::sin(th) + noise_.Next(0, rng_);
  x[1] = std::cos(th) + noise_.Next(1, rng_);
  x[2] = Omega() / p_.omega_scale + noise_.Next(2, rng_);
}

void PendulumWorld::Act(const Eigen::VectorXd& y) {
  // m l² ω̇ = −μ ω + m g l sin θ + u (gravity from ODE, friction and motor as torques).
  const double w = Omega();
  double u = 0;
  if (servo_) {
    // Servo (thesis eqs 2.19, 2.20 as docs/robots.md "Servo motor model", range [−π, π]) on the hinge
    // angle from the hanging rest, the joint's own angle: at y = ±1 the target is upright from
    // either side, and as the angle wraps past upright the error jumps by 2π, so a saturated
    // command keeps the pendulum turning in its direction. ODE's joint motor reaches the
    // commanded velocity within the step unless that needs more than the torque limit.
    constexpr double kPi = std::numbers::pi;
    double phi = Theta() - kPi;
    if (phi <= -kPi) phi += 2 * kPi;
    const double err = kPi * std::clamp(y[0], -1.0, 1.0) - phi;
    dJointSetHingeParam(impl_->hinge, dParamVel, p_.servo_velocity / 2 * err);
    dJointSetHingeParam(impl_->hinge, dParamFMax, p_.max_torque * std::tanh(std::abs(err) / kPi));
  } else {
    u = p_.max_torque * std::clamp(y[0], -1.0, 1.0);
  }
  dBodyAddTorque(impl_->bob, 0, u - p_.friction * w, 0);
  impl_->world.Step(kControlPeriod);
}

void PendulumWorld::State(Eigen::VectorXd& s) const {
  s[0] = Theta();
  s[1] = Omega();
  const dReal* pos = dBodyGetPosition(impl_->bob);
  const dReal* q = dBodyGetQuaternion(impl_->bob);
  for (int i = 0; i < 3; ++i) s[2 + i] = pos[i];
  for (int i = 0; i < 4; ++i) s[5 + i] = q[i];
}

std::optional<WorldFault> PendulumWorld::Check() const {
  const dReal* pos = dBodyGetPosition(impl_->bob);
  const double w = Omega();
  if (!std::isfinite(pos[0]) || !std::isfinite(pos[1]) || !std::isfinite(pos[2]) || !std::isfinite(w))
    return WorldFault{"pendulum state is not finite"};
  if (std::abs(w) > p_.max_speed) return WorldFault{"pendulum angular speed exceeds max_speed"};
  const double r = std::sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2]);
  if (std::abs(r - p_.length) > 0.1 * p_.length) return WorldFault{"pendulum hinge came apart"};
  return std::nullopt;
}

}  // namespace homeo::robots
