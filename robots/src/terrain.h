#pragma once
// ODE geometry of the arena (private to the robots library): heightfield floor and four walls.

#include <vector>

#include "homeo/robots/terrain.h"
#include "ode_world.h"

namespace homeo::robots::detail {

/// Builds the floor (an ODE heightfield: trimesh is not thread-safe in this ODE build) and the
/// walls into the world's space; owns and destroys those geoms. Must be destroyed before the
/// OdeWorld it was built in.
class Terrain {
 public:
  Terrain(OdeWorld& world, const TerrainParams& p);
  ~Terrain();
  Terrain(const Terrain&) = delete;
  Terrain& operator=(const Terrain&) = delete;
  double Height(double x, double y) const { return TerrainHeight(p_, x, y); }
  /// True if (x, y) is inside the walls, with `margin` metres of slack.
  bool Inside(double x, double y, double margin) const;

 private:
  TerrainParams p_;
  Material ground_ = kPlastic;
  dHeightfieldDataID data_ = nullptr;
  std::vector<dGeomID> geoms_;
};

}  // namespace homeo::robots::detail
