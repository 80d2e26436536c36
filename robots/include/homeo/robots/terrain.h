#pragma once
// The arena every mobile robot lives in (thesis Ch. 4): a walled square whose floor is a field
// of regular bumps; difficulty α ∈ [0, 1] scales their height (0: flat).

#include <algorithm>
#include <cmath>
#include <numbers>

namespace homeo::robots {

struct TerrainParams {
  double difficulty = 0.0;
  double bump_height = 0.2;
  double bump_spacing = 2.0;
  double arena_size = 40.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("terrain.difficulty", difficulty, 0, 1, "",
           "terrain difficulty α: bump height = α·bump_height (0: flat; 1: steepest, still traversable)");
    v.Real("terrain.bump_height", bump_height, 0, 0.5, "m",
           "peak height of the bumps at α = 1 (steepest slope α·π·height/spacing: 17° at α = 1)");
    v.Real("terrain.bump_spacing", bump_spacing, 0.5, 20, "m",
           "distance between bump peaks; the flat channels between them run along x and y");
    v.Real("terrain.arena_size", arena_size, 4, 400, "m",
           "side of the walled square arena (walls at ±arena_size/2); the coverage grid's cells are twice the robot's "
           "diameter "
           "(20×20 by default)");
  }
};

/// Terrain height (m) at world (x, y): zero along the lines x, y = k·spacing (channels), peaks
/// of α·bump_height halfway between them.
inline double TerrainHeight(const TerrainParams& p, double x, double y) {
  const double w = 2 * std::numbers::pi / p.bump_spacing;
  return p.difficulty * p.bump_height * 0.25 * (1 - std::cos(w * x)) * (1 - std::cos(w * y));
}

/// Cells per side of the coverage grid over the arena for a robot of this diameter: cell side
/// ≈ twice the diameter (thesis Sec 4.5.1).
inline int CoverageCells(const TerrainParams& p, double diameter) {
  return std::max(1, static_cast<int>(std::lround(p.arena_size / (2.0 * diameter))));
}

}  // namespace homeo::robots
