#pragma once
// Process- and thread-level set-up of the physics engine (ODE), without exposing ODE types.

namespace homeo::robots {

/// Initialises ODE once per process (dInitODE2). Safe to call many times from any thread.
void InitPhysics();

/// Prepares the calling thread to use ODE (dAllocateODEDataForThread); call in every worker
/// thread before it creates or steps a world. Cheap after the first call on a thread.
void PrepareThreadForPhysics();

/// ODE's configuration string (dGetConfiguration), for provenance.
const char* PhysicsConfiguration();

}  // namespace homeo::robots
