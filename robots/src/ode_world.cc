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
  dWorldSetStepThreadingImplementation(world_, dThreadingImplementationGetFunctions(threading_),
                                       threading_);
  // ROBOTS.md simulation loop settings.
  dWorldSetERP(world_, 0.3);
  dWorldSetCFM(world_, 1e-4);
  dWorldSetContactMaxCorrectingVel(world_, 100.0);
  dWorldSetContactSurfaceLayer(world_, 0.001);
}

OdeWorld::~OdeWorld() {
  if (world_) {
    dWorldSetStepThreadingImplementation(world_, nullptr, nullptr);
    dWorldDestroy(world_);
  }
  if (threading_) dThreadingFreeImplementation(threading_);
}

}  // namespace detail
}  // namespace homeo::robots
