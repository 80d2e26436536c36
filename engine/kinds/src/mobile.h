#pragma once
// What every robot in the arena shares (thesis Ch. 4): the terrain's fields, the planar metrics
// (coverage, path length, mean speed) and the coverage grid. Private to the kinds library.

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "homeo/analysis/metrics.h"
#include "homeo/kinds/registry.h"
#include "homeo/robots/terrain.h"

namespace homeo::engine::kinds {

/// The coverage grid of a robot of this diameter in this arena (cell side twice the diameter).
inline CoverageGrid ArenaGrid(const robots::TerrainParams& t, double diameter) {
  return {t.arena_size / 2, robots::CoverageCells(t, diameter)};
}

/// A body slower than this in the plane (m/s) counts as not moving for the `stuck` metric.
inline constexpr double kStuckSpeed = 0.02;

/// Thesis Sec 4.5.1: coverage (percent of grid cells visited by the body centre), path length in
/// the plane (m), mean planar speed (m/s) and `stuck`, the share of control steps in which the body
/// centre moved slower than kStuckSpeed in the plane; from the "pose" dataset's x and y.
MetricDef PlanarMetrics(const CoverageGrid& grid);

/// The mean of |state[column]| (abs) or of state[column], as a metric named `name`.
MetricDef MeanOfState(const std::string& name, const std::string& dataset, const std::string& column, bool abs);

/// The config of a robot of world type W in the arena: W(params, rng) builds it, W::Diameter
/// sizes its coverage grid, and its metrics start with the planar ones.
template <class P, class W>
class ArenaRobotConfig : public RobotConfigOf<P> {
 public:
  using ConfigOf<P, RobotConfig>::ConfigOf;
  std::unique_ptr<robots::World> MakeWorld(Rng& rng) const override { return std::make_unique<W>(this->params, rng); }
  std::optional<CoverageGrid> Coverage() const override {
    return ArenaGrid(this->params.terrain, W::Diameter(this->params));
  }
  std::vector<MetricDef> Metrics() const override { return {PlanarMetrics(*Coverage())}; }
};

/// The default plot of every arena robot (thesis Fig 4.3): its path with the visited cells,
/// one panel per terrain difficulty when that is swept.
inline TrajectoryPlotDef ArenaPathPlot(const std::string& kind) {
  return {"pose[0]",
          {"pose[1]"},
          true,
          kind + ": path over the arena with the visited coverage cells (thesis Fig 4.3)",
          {"robot.terrain.difficulty"}};
}

}  // namespace homeo::engine::kinds
