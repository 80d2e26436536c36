#pragma once
// The arena every mobile robot lives in (thesis Ch. 4): a walled square whose floor is a field
// of regular bumps; difficulty α ∈ [0, 1] scales their height (0: flat).

#include <algorithm>
#include <cmath>
#include <numbers>

namespace homeo::robots {

struct TerrainParams {
  double difficulty = 0.0;    ///< α ∈ [0, 1]: bump height = α · bump_height (0: flat)
  double bump_height = 0.2;   ///< m, peak height of a bump at α = 1 (max slope α·π·h/spacing: 17° at α = 1)
  double bump_spacing = 2.0;  ///< m, distance between bump peaks (and between the flat channels)
  double arena_size = 40.0;   ///< m, side of the square arena (walls at ±arena_size/2)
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
