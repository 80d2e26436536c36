#pragma once
// ODE geometry of the arena (private to the robots library): the floor (a bump heightfield, or
// flat ground with a lattice of boxes) and four walls (docs/robots.md#arena-and-terrain).

#include <string>

#include "homeo/robots/terrain.h"
#include "ode_world.h"

namespace homeo::robots::detail {

/// Builds the floor and the walls; the world owns those geoms and the heightfield data.
///
/// "bumps": an ODE heightfield (trimesh collisions are not thread-safe in this ODE build) and the
/// walls, straight in the world's space, as they always were (their creation order is part of
/// every bump trial's numbers).
/// "boxes": a ground plane, the walls and one static box (dCreateBox, no body) per lattice node
/// wholly inside the walls, all in a simple space of their own nested in the world's space. The
/// world's broad phase then sees the whole terrain as one geom: its static pairs are never tested,
/// and each robot geom is tested against the terrain's geoms once (OdeWorld::NearCallback).
///
/// The terrain holds the ground's material, which its geoms point to: it must live as long as the
/// world is stepped (robots keep it next to the world in their Impl).
class Terrain {
 public:
  /// Throws std::invalid_argument for a box lattice whose boxes would touch (box_size ≥ box_pitch).
  Terrain(OdeWorld& world, const TerrainParams& p);
  Terrain(const Terrain&) = delete;
  Terrain& operator=(const Terrain&) = delete;
  double Height(double x, double y) const { return TerrainHeight(p_, x, y); }
  /// True if (x, y) is inside the walls, with `margin` metres of slack.
  bool Inside(double x, double y, double margin) const;
  /// Checks a robot's start: the disc of `radius` around (x, y) (its footprint) must not lie partly
  /// on a box; it may lie wholly on one (the robot then starts on its top, Height(x, y)) or wholly
  /// off the boxes. Throws std::invalid_argument naming `robot` otherwise. Nothing to check on bumps.
  void CheckStart(double x, double y, double radius, const std::string& robot) const;

 private:
  TerrainParams p_;
  Material ground_;
};

}  // namespace homeo::robots::detail
