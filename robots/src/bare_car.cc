#include <ode/ode.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "homeo/robots/physics.h"

namespace homeo::robots {
namespace {

struct Car {
  dWorldID world = nullptr;
  dSpaceID space = nullptr;
  dJointGroupID contacts = nullptr;
};

void Near(void* data, dGeomID a, dGeomID b) {
  auto* car = static_cast<Car*>(data);
  dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
  if (ba && bb && dAreConnected(ba, bb)) return;
  dContact c[4];
  const int n = dCollide(a, b, 4, &c[0].geom, sizeof(dContact));
  for (int i = 0; i < n; ++i) {
    c[i].surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
    c[i].surface.mu = 2.4;
    c[i].surface.soft_erp = 0.5;
    c[i].surface.soft_cfm = 0.01;
    dJointAttach(dJointCreateContact(car->world, car->contacts, &c[i]), ba, bb);
  }
}

}  // namespace

double BareCarRate(double seconds) {
  PrepareThreadForPhysics();
  Car car;
  car.world = dWorldCreate();
  dThreadingImplementationID threading = dThreadingAllocateSelfThreadedImplementation();
  dWorldSetStepThreadingImplementation(car.world, dThreadingImplementationGetFunctions(threading), threading);
  dWorldSetGravity(car.world, 0, 0, -9.81);
  dWorldSetERP(car.world, 0.3);
  dWorldSetCFM(car.world, 1e-4);
  car.space = dSimpleSpaceCreate(nullptr);
  car.contacts = dJointGroupCreate(0);

  // Ground: a 40 m heightfield sampled every 0.25 m, gently rolling (±5 cm).
  const int samples = 161;
  std::vector<double> heights(static_cast<std::size_t>(samples) * samples);
  for (int j = 0; j < samples; ++j)
    for (int i = 0; i < samples; ++i)
      heights[static_cast<std::size_t>(j) * samples + i] = 0.05 * std::sin(0.5 * i) * std::cos(0.5 * j) + 0.05;
  dHeightfieldDataID hd = dGeomHeightfieldDataCreate();
  dGeomHeightfieldDataBuildDouble(hd, heights.data(), 0, 40.0, 40.0, samples, samples, 1.0, 0.0, 1.0, 0);
  dGeomHeightfieldDataSetBounds(hd, 0.0, 0.1);
  dGeomID ground = dCreateHeightfield(car.space, hd, 1);
  dMatrix3 r;
  dRFromAxisAndAngle(r, 1, 0, 0, M_PI / 2);
  dGeomSetRotation(ground, r);

  // Chassis: a capsule along x (0.5 m long, radius 0.25, 8 kg); four 1 kg sphere wheels of radius
  // 1/6 m on hinges about y, each with a velocity motor holding 0 rad/s with at most 3 N m.
  const double z0 = 0.5;
  dBodyID body = dBodyCreate(car.world);
  dMass m;
  dMassSetCapsuleTotal(&m, 8.0, 1, 0.25, 0.5);
  dBodySetMass(body, &m);
  dBodySetPosition(body, 0, 0, z0);
  dGeomID cap = dCreateCapsule(car.space, 0.25, 0.5);
  dGeomSetBody(cap, body);
  dRFromAxisAndAngle(r, 0, 1, 0, M_PI / 2);
  dGeomSetOffsetRotation(cap, r);
  std::vector<dGeomID> geoms = {ground, cap};
  std::vector<dBodyID> bodies = {body};
  std::vector<dJointID> hinges;
  const double at[4][2] = {{0.25, 0.3}, {0.25, -0.3}, {-0.25, 0.3}, {-0.25, -0.3}};
  for (const auto& w : at) {
    dBodyID wb = dBodyCreate(car.world);
    dMassSetSphereTotal(&m, 1.0, 1.0 / 6.0);
    dBodySetMass(wb, &m);
    dBodySetPosition(wb, w[0], w[1], z0 - 0.133);
    dGeomID g = dCreateSphere(car.space, 1.0 / 6.0);
    dGeomSetBody(g, wb);
    dJointID h = dJointCreateHinge(car.world, nullptr);
    dJointAttach(h, wb, body);
    dJointSetHingeAnchor(h, w[0], w[1], z0 - 0.133);
    dJointSetHingeAxis(h, 0, 1, 0);
    dJointSetHingeParam(h, dParamFMax, 3.0);
    dJointSetHingeParam(h, dParamVel, 0.0);
    geoms.push_back(g);
    bodies.push_back(wb);
    hinges.push_back(h);
  }

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  long steps = 0;
  double elapsed = 0;
  do {
    for (int k = 0; k < 64; ++k) {
      dSpaceCollide(car.space, &car, &Near);
      dWorldStep(car.world, 0.01);
      dJointGroupEmpty(car.contacts);
    }
    steps += 64;
    elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  } while (elapsed < seconds);

  dJointGroupDestroy(car.contacts);
  for (dJointID h : hinges) dJointDestroy(h);
  for (dGeomID g : geoms) dGeomDestroy(g);
  dGeomHeightfieldDataDestroy(hd);
  for (dBodyID b : bodies) dBodyDestroy(b);
  dSpaceDestroy(car.space);
  dWorldSetStepThreadingImplementation(car.world, nullptr, nullptr);
  dWorldDestroy(car.world);
  dThreadingFreeImplementation(threading);
  return static_cast<double>(steps) / elapsed;
}

}  // namespace homeo::robots
