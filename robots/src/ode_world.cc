#include "ode_world.h"

#include <mutex>

#include "homeo/robots/physics.h"

namespace homeo::robots {

void InitPhysics() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
}

void PrepareThreadForPhysics() {
  InitPhysics();
  thread_local bool prepared = false;
  if (!prepared) {
    dAllocateODEDataForThread(dAllocateMaskAll);
    prepared = true;
  }
}

const char* PhysicsConfiguration() { return dGetConfiguration(); }

namespace detail {

OdeWorld::OdeWorld() {
  PrepareThreadForPhysics();
  world_ = dWorldCreate();
  threading_ = dThreadingAllocateSelfThreadedImplementation();
  dWorldSetStepThreadingImplementation(world_, dThreadingImplementationGetFunctions(threading_), threading_);
  // docs/robots.md simulation loop settings.
  dWorldSetERP(world_, 0.3);
  dWorldSetCFM(world_, 1e-4);
  dWorldSetContactMaxCorrectingVel(world_, 100.0);
  dWorldSetContactSurfaceLayer(world_, 0.001);
}

dSpaceID OdeWorld::space() {
  if (!space_) {
    space_ = dSimpleSpaceCreate(nullptr);  // worlds have few geoms: 15-20% faster than a hash space
    dSpaceSetCleanup(space_, 0);           // owned geoms are destroyed by ~OdeWorld, before the space
    contacts_ = dJointGroupCreate(0);
  }
  return space_;
}

namespace {
constexpr int kMaxContacts = 10;  // per geom pair (at most)

/// Appends `h` to `owned`; if that fails, destroys `h` before rethrowing, so it never leaks.
template <class Handle>
Handle Record(std::vector<Handle>& owned, Handle h, void (*destroy)(Handle)) {
  try {
    owned.push_back(h);
  } catch (...) {
    if (h) destroy(h);
    throw;
  }
  return h;
}
}  // namespace

dBodyID OdeWorld::Own(dBodyID b) { return Record(bodies_, b, &dBodyDestroy); }
dJointID OdeWorld::Own(dJointID j) { return Record(joints_, j, &dJointDestroy); }
dGeomID OdeWorld::Own(dGeomID g) { return Record(geoms_, g, &dGeomDestroy); }
dHeightfieldDataID OdeWorld::Own(dHeightfieldDataID d) {
  return Record(heightfields_, d, &dGeomHeightfieldDataDestroy);
}

// Contact joints between touching geoms, with the pair's material (docs/robots.md formulas).
void OdeWorld::NearCallback(void* data, dGeomID a, dGeomID b) {
  // A nested space (the box terrain's, robots/src/terrain.h) against a geom: collide the geom with
  // each geom of that space.
  if (dGeomIsSpace(a) || dGeomIsSpace(b)) {
    dSpaceCollide2(a, b, data, &NearCallback);
    return;
  }
  auto* self = static_cast<OdeWorld*>(data);
  dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
  if (!ba && !bb) return;  // two static geoms
  if (ba && bb && dAreConnected(ba, bb)) return;
  dContact c[kMaxContacts];
  const int n = dCollide(a, b, self->max_contacts_, &c[0].geom, sizeof(dContact));
  if (n == 0) return;
  const auto* ma = static_cast<const Material*>(dGeomGetData(a));
  const auto* mb = static_cast<const Material*>(dGeomGetData(b));
  if (!ma) ma = &kPlastic;
  if (!mb) mb = &kPlastic;
  // ODE's heightfield collider places a sphere's contact on the triangle, not under the sphere
  // centre; on a sloped cell the normal force then has a lever arm (measured: a resting sphere at
  // a channel crossing at α = 1 rolled 7.9 m in 60 s). Put the contact on the sphere's surface
  // along the normal instead.
  for (dGeomID g : {a, b}) {
    if (dGeomGetClass(g) != dSphereClass) continue;
    const dReal* c0 = dGeomGetPosition(g);
    const double r = dGeomSphereGetRadius(g);
    for (int i = 0; i < n; ++i) {
      dContactGeom& cg = c[i].geom;
      double nx = cg.normal[0], ny = cg.normal[1], nz = cg.normal[2];
      if ((c0[0] - cg.pos[0]) * nx + (c0[1] - cg.pos[1]) * ny + (c0[2] - cg.pos[2]) * nz < 0) {
        nx = -nx, ny = -ny, nz = -nz;  // orient from the contact towards the sphere centre
      }
      cg.pos[0] = c0[0] - (r - cg.depth / 2) * nx;
      cg.pos[1] = c0[1] - (r - cg.depth / 2) * ny;
      cg.pos[2] = c0[2] - (r - cg.depth / 2) * nz;
    }
  }
  const double dt = self->dt_;
  const double k1 = ma->hardness, k2 = mb->hardness;
  const double kp = 100.0 * k1 * k2 / (k1 + k2);
  const double kd = 50.0 * ((1 - ma->elasticity) * k2 + (1 - mb->elasticity) * k1) / (k1 + k2);
  for (int i = 0; i < n; ++i) {
    dSurfaceParameters& s = c[i].surface;
    s.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactSlip1 | dContactSlip2;
    s.mu = ma->roughness * mb->roughness;
    s.soft_erp = dt * kp / (dt * kp + kd);
    s.soft_cfm = 1.0 / (dt * kp + kd);
    s.slip1 = s.slip2 = ma->slip + mb->slip;
    dJointID j = dJointCreateContact(self->world_, self->contacts_, &c[i]);
    dJointAttach(j, ba, bb);
  }
}

void OdeWorld::Step(double dt) {
  dt_ = dt;
  if (space_) dSpaceCollide(space_, this, &NearCallback);
  dWorldStep(world_, dt);
  if (contacts_) dJointGroupEmpty(contacts_);
}

OdeWorld::~OdeWorld() {
  // Joints before the bodies they attach; geoms before the heightfield data they read and the
  // bodies they are placed on; everything before the space and the world. Newest first within
  // each kind.
  if (contacts_) dJointGroupDestroy(contacts_);
  for (auto j = joints_.rbegin(); j != joints_.rend(); ++j)
    if (*j) dJointDestroy(*j);
  for (auto g = geoms_.rbegin(); g != geoms_.rend(); ++g)
    if (*g) dGeomDestroy(*g);
  for (auto h = heightfields_.rbegin(); h != heightfields_.rend(); ++h)
    if (*h) dGeomHeightfieldDataDestroy(*h);
  for (auto b = bodies_.rbegin(); b != bodies_.rend(); ++b)
    if (*b) dBodyDestroy(*b);
  if (space_) dSpaceDestroy(space_);
  if (world_) {
    dWorldSetStepThreadingImplementation(world_, nullptr, nullptr);
    dWorldDestroy(world_);
  }
  if (threading_) dThreadingFreeImplementation(threading_);
}

}  // namespace detail
}  // namespace homeo::robots
