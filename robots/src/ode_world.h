#pragma once
// RAII ownership of the ODE objects a world uses (private to the robots library).

#include <ode/ode.h>

namespace homeo::robots::detail {

/// Owns a dWorld with its own self-threaded step implementation (DESIGN.md: worlds stepped in
/// parallel crash without one each), plus the contact joint group. Settings per ROBOTS.md.
class OdeWorld {
 public:
  OdeWorld();
  ~OdeWorld();
  OdeWorld(const OdeWorld&) = delete;
  OdeWorld& operator=(const OdeWorld&) = delete;

  dWorldID id() const { return world_; }
  /// One dWorldStep of dt seconds (deterministic across threads; QuickStep is not offered).
  void Step(double dt) { dWorldStep(world_, dt); }

 private:
  dThreadingImplementationID threading_ = nullptr;
  dWorldID world_ = nullptr;
};

}  // namespace homeo::robots::detail
