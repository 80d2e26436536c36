#pragma once
// ODE geometry of the arena (private to the robots library): heightfield floor and four walls.

#include "homeo/robots/terrain.h"
#include "ode_world.h"

namespace homeo::robots::detail {

/// Builds the floor (an ODE heightfield: trimesh is not thread-safe in this ODE build) and the
/// walls into the world's space; the world owns those geoms and the heightfield data. The
/// terrain keeps only its parameters, so it may be destroyed before or after the world.
class Terrain {
 public:
  Terrain(OdeWorld& world, const TerrainParams& p);
  Terrain(const Terrain&) = delete;
  Terrain& operator=(const Terrain&) = delete;
  double Height(double x, double y) const { return TerrainHeight(p_, x, y); }
  /// True if (x, y) is inside the walls, with `margin` metres of slack.
  bool Inside(double x, double y, double margin) const;

 private:
  TerrainParams p_;
};

}  // namespace homeo::robots::detail
