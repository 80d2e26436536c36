#pragma once
// RAII ownership of the ODE objects a world uses (private to the robots library).

#include <ode/ode.h>

namespace homeo::robots::detail {

/// Contact material of a geom (ROBOTS.md): roughness r, hardness k, elasticity e, slip s.
struct Material {
  double roughness, hardness, elasticity, slip;
};
inline constexpr Material kPlastic{0.8, 40.0, 0.5, 0.01};
/// rubber(k): r 3, hardness k, e 0.95, s 0.
constexpr Material Rubber(double hardness) { return {3.0, hardness, 0.95, 0.0}; }

/// Owns a dWorld with its own self-threaded step implementation (DESIGN.md: worlds stepped in
/// parallel crash without one each), plus the contact joint group. Settings per ROBOTS.md.
class OdeWorld {
 public:
  OdeWorld();
  ~OdeWorld();
  OdeWorld(const OdeWorld&) = delete;
  OdeWorld& operator=(const OdeWorld&) = delete;

  dWorldID id() const { return world_; }
  /// The collision space (created on first use; geoms put in it collide with each other).
  dSpaceID space();
  /// Tags a geom with its contact material (the material must outlive the world).
  static void SetMaterial(dGeomID g, const Material* m) { dGeomSetData(g, const_cast<Material*>(m)); }
  /// Collides the space (if any) with the ROBOTS.md contact model, then one dWorldStep of dt
  /// seconds (deterministic across threads; QuickStep is not offered).
  void Step(double dt);
  /// Contact points kept per touching geom pair (1..10; default 10). Each costs three rows of
  /// the dense LCP that dWorldStep solves, so many-bodied robots keep fewer.
  void set_max_contacts(int n) { max_contacts_ = n < 1 ? 1 : (n > 10 ? 10 : n); }

 private:
  static void NearCallback(void* data, dGeomID a, dGeomID b);
  dThreadingImplementationID threading_ = nullptr;
  dWorldID world_ = nullptr;
  dSpaceID space_ = nullptr;
  dJointGroupID contacts_ = nullptr;
  double dt_ = 0.01;
  int max_contacts_ = 10;
};

}  // namespace homeo::robots::detail
