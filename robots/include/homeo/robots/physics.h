#pragma once
// Process- and thread-level set-up of the physics engine (ODE), without exposing ODE types.

namespace homeo::robots {

/// Initialises ODE once per process (dInitODE2). Safe to call many times from any thread.
void InitPhysics();

/// Prepares the calling thread to use ODE (dAllocateODEDataForThread); call in every worker
/// thread before it creates or steps a world. Cheap after the first call on a thread.
void PrepareThreadForPhysics();

/// Steps per second, over about `seconds` on the calling thread, of a bare ODE four-wheel car on
/// a heightfield: the rover's bodies, joints and world settings, built and stepped with ODE calls
/// alone (no homeo world, materials, sensors or checks), wheels held at 0 rad/s. `homeo bench`'s
/// side-by-side reference for the rover's physics row (docs/performance.md "Rover physics").
double BareCarRate(double seconds);

/// ODE's configuration string (dGetConfiguration), for provenance.
const char* PhysicsConfiguration();

}  // namespace homeo::robots
