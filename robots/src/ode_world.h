#pragma once
// RAII ownership of the ODE objects a world uses (private to the robots library).

#include <ode/ode.h>

#include <vector>

namespace homeo::robots::detail {

/// Contact material of a geom (docs/robots.md): roughness r, hardness k, elasticity e, slip s.
struct Material {
  double roughness, hardness, elasticity, slip;
};
inline constexpr Material kPlastic{0.8, 40.0, 0.5, 0.01};
/// rubber(k): r 3, hardness k, e 0.95, s 0.
constexpr Material Rubber(double hardness) { return {3.0, hardness, 0.95, 0.0}; }

/// Owns a dWorld with its own self-threaded step implementation (docs/storage.md#ode-facts: worlds stepped in
/// parallel crash without one each), plus the contact joint group, the collision space and every
/// body, joint, geom and heightfield data handed to Own(). Settings per docs/robots.md.
///
/// A robot creates its ODE objects as before (the creation order, and the order geoms enter the
/// space, decide ODE's collision and solver order, so they stay the robot's) and hands each to
/// Own() at once; the robot then keeps only plain handles and needs no destructor. The world
/// destroys what it owns in the one order ODE needs: the contact joints and owned joints, then
/// the geoms (each leaves the space), the heightfield data, the bodies, then the space, the
/// world and its threading implementation.
class OdeWorld {
 public:
  OdeWorld();
  ~OdeWorld();
  OdeWorld(const OdeWorld&) = delete;
  OdeWorld& operator=(const OdeWorld&) = delete;

  dWorldID id() const { return world_; }
  /// The collision space (created on first use; geoms put in it collide with each other).
  dSpaceID space();

  /// Takes ownership of an object created for this world and returns it (destroyed with the
  /// world; if recording it fails, it is destroyed at once and the error rethrown). A space
  /// nested in space() is owned as a geom (created before, so destroyed after, the geoms in it).
  dBodyID Own(dBodyID b);
  dJointID Own(dJointID j);
  dGeomID Own(dGeomID g);
  dHeightfieldDataID Own(dHeightfieldDataID d);

  /// Tags a geom with its contact material (read while stepping: the material must outlive the
  /// last Step()).
  static void SetMaterial(dGeomID g, const Material* m) { dGeomSetData(g, const_cast<Material*>(m)); }
  /// Collides the space (if any) with the docs/robots.md contact model, then one dWorldStep of dt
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
  std::vector<dBodyID> bodies_;
  std::vector<dJointID> joints_;
  std::vector<dGeomID> geoms_;
  std::vector<dHeightfieldDataID> heightfields_;
  double dt_ = 0.01;
  int max_contacts_ = 10;
};

}  // namespace homeo::robots::detail
