#pragma once
// The arena every mobile robot lives in (thesis Ch. 4, docs/robots.md#arena-and-terrain): a walled
// square whose floor is one of two terrains of difficulty α ∈ [0, 1] (0: flat):
//   "bumps" (the default): an ODE heightfield of regular cosine bumps whose height α scales;
//   "boxes": the thesis's experiment set-up, flat ground with a square lattice of fixed boxes
//            whose height is α·box_height (α = 1: 1 m blocks with 2 m channels between them).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace homeo::robots {

struct TerrainParams {
  std::string kind = "bumps";
  double difficulty = 0.0;
  double bump_height = 0.2;
  double bump_spacing = 2.0;
  double box_pitch = 3.0;
  double box_size = 1.0;
  double box_height = 1.0;
  double box_offset = 1.5;
  double arena_size = 40.0;
  double wall_thickness = 0.5;
  double wall_height = 0.0;      ///< 0: 1 m above the floor's highest point
  double ground_hardness = 0.0;  ///< 0: plastic ground; k > 0: rubber(k)

  bool Boxes() const { return kind == "boxes"; }

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Choice(
        "terrain.kind", kind, {"bumps", "boxes"},
        "the floor: \"bumps\", a heightfield of regular cosine bumps; \"boxes\", flat ground with a square lattice "
        "of fixed boxes α·box_height high (the thesis's experiment set-up, docs/robots.md#arena-and-terrain)");
    v.Real("terrain.difficulty", difficulty, 0, 1, "",
           "terrain difficulty α: bump height = α·bump_height, box height = α·box_height (0: flat; 1: steepest, "
           "still traversable)");
    v.Real("terrain.bump_height", bump_height, 0, 0.5, "m",
           "bumps: peak height of the bumps at α = 1 (steepest slope α·π·height/spacing: 17° at α = 1)");
    v.Real("terrain.bump_spacing", bump_spacing, 0.5, 20, "m",
           "bumps: distance between bump peaks; the flat channels between them run along x and y");
    v.Real("terrain.box_pitch", box_pitch, 0.5, 50, "m",
           "boxes: distance between neighbouring box centres along x and along y (channels pitch − size wide)");
    v.Real("terrain.box_size", box_size, 0.05, 50, "m", "boxes: side of each box's square footprint");
    v.Real("terrain.box_height", box_height, 0, 10, "m", "boxes: box height at α = 1 (height = α·box_height)");
    v.Real("terrain.box_offset", box_offset, -50, 50, "m",
           "boxes: x and y of one box centre relative to the arena centre (the lattice repeats every box_pitch; "
           "half the pitch puts a channel crossing at the centre); only boxes wholly inside the walls are built");
    v.Real("terrain.arena_size", arena_size, 4, 400, "m",
           "side of the walled square arena (walls at ±arena_size/2); the coverage grid's cells are twice the robot's "
           "diameter (20×20 by default)");
    v.Real("terrain.wall_thickness", wall_thickness, 0.01, 10, "m", "thickness of the four walls");
    v.Real("terrain.wall_height", wall_height, 0, 20, "m",
           "height of the walls above z = 0; 0: 1 m above the floor's highest point");
    v.Real("terrain.ground_hardness", ground_hardness, 0, 1000, "",
           "ground material: 0 plastic; k > 0 rubber of hardness k (the thesis's set-up: 5; docs/robots.md#contact-"
           "materials)");
  }
};

namespace detail {
/// Centre of the lattice box nearest to coordinate u along one axis (boxes terrain).
inline double NearestBoxCentre(const TerrainParams& p, double u) {
  return p.box_offset + std::round((u - p.box_offset) / p.box_pitch) * p.box_pitch;
}
/// True if a box centred at c along one axis lies wholly inside the walls (only those are built).
inline bool BoxInsideWalls(const TerrainParams& p, double c) {
  return std::abs(c) + p.box_size / 2 <= p.arena_size / 2;
}
}  // namespace detail

/// Terrain height (m) at world (x, y). Bumps: zero along the lines x, y = k·spacing (channels),
/// peaks of α·bump_height halfway between them. Boxes: α·box_height on a box's footprint (edges
/// included), 0 elsewhere.
inline double TerrainHeight(const TerrainParams& p, double x, double y) {
  if (p.Boxes()) {
    const double h = p.difficulty * p.box_height;
    if (h <= 0) return 0.0;
    const double cx = detail::NearestBoxCentre(p, x), cy = detail::NearestBoxCentre(p, y);
    const bool on = std::abs(x - cx) <= p.box_size / 2 && std::abs(y - cy) <= p.box_size / 2 &&
                    detail::BoxInsideWalls(p, cx) && detail::BoxInsideWalls(p, cy);
    return on ? h : 0.0;
  }
  const double w = 2 * std::numbers::pi / p.bump_spacing;
  return p.difficulty * p.bump_height * 0.25 * (1 - std::cos(w * x)) * (1 - std::cos(w * y));
}

/// Cells per side of the coverage grid over the arena for a robot of this diameter: cell side
/// ≈ twice the diameter (thesis Sec 4.5.1).
inline int CoverageCells(const TerrainParams& p, double diameter) {
  return std::max(1, static_cast<int>(std::lround(p.arena_size / (2.0 * diameter))));
}

}  // namespace homeo::robots
