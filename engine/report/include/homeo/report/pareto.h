#pragma once
// `homeo pareto`: non-dominated fronts of a finished (or running) sweep, read from results.sqlite.
// Repetitions of a parameter point are aggregated (mean, sd, n, 95 % CI), points are ranked per
// group, and each group's front gets a hypervolume against one reference point for all groups.

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "homeo/analysis/pareto.h"
#include "homeo/data/results_db.h"
#include "homeo/run/run_dir.h"

namespace homeo::engine {

struct Objective {
  std::string name;  ///< a numeric column of the results view (a metric, wall_time, ...)
  int sense = 1;     ///< +1 maximise, −1 minimise
};

struct ParetoRequest {
  std::vector<Objective> objectives;
  std::vector<std::string> by;  ///< parameter paths: one front per combination of their values
  /// Parameter paths that make a point; empty: every one with two or more values (NULL aside)
  /// among the trials read that have every objective, except those in `by`.
  std::vector<std::string> over;
  std::vector<double> reference;        ///< one per objective; empty: derived from the points
  std::string where;                    ///< optional SQL condition on the results view
  std::vector<std::string> candidates;  ///< the paths a default `over` is chosen from (empty: all)
};

/// One cell of the results view as text with its kind.
struct Cell {
  std::string text;
  data::CellKind kind = data::CellKind::kNull;
};

struct ParetoPoint {
  std::vector<Cell> over;                    ///< values of the request's `over` paths
  std::size_t trials = 0;                    ///< done trials at this point (each has every objective)
  std::vector<analysis::Summary> objective;  ///< per objective, over the trials that have a value
  int rank = 0;                              ///< 1: on the front
};

struct ParetoGroup {
  std::vector<Cell> by;
  std::vector<ParetoPoint> points;  ///< ranked points: by rank, then best first objective
  std::size_t front = 0;            ///< points of rank 1
  double hypervolume = 0;
};

struct ParetoResult {
  ParetoRequest request;  ///< with `over` and `reference` resolved
  bool derived_reference = false;
  std::size_t trials = 0;            ///< done trials read
  std::size_t left_out_trials = 0;   ///< done trials without a value of every objective (not used)
  std::size_t beyond_reference = 0;  ///< points not strictly better than the reference in every objective
  std::vector<ParetoGroup> groups;   ///< in the order of the results view
};

/// Reads the done trials of `db` and computes the fronts. Throws data::QueryError for a request
/// that does not fit the run (unknown or non-numeric column, wrong reference size, bad --where).
ParetoResult ComputePareto(data::ResultsDb& db, const ParetoRequest& request);

/// Throws data::QueryError unless `where` is a condition that stays inside its parentheses
/// ("1) OR (1" would widen the query it is put into), outside quotes and comments.
void CheckSqlCondition(const std::string& where);

/// "max coverage, min pred_error by model.kind over controller.eps_c, model.eps_a": the default
/// name of an analysis in the pareto table.
std::string ParetoAnalysisName(const ParetoResult& r);

/// Prints the result as "table", "csv" or "json".
void PrintPareto(const ParetoResult& r, const std::string& format, std::ostream& out);

/// The rows of the pareto table for this result (one per group × point × objective).
std::vector<data::ParetoRow> ParetoRows(const ParetoResult& r);

/// A request that does not fit the run (bad objective, --where, --ref; or nothing to rank).
class ParetoError : public BadInput {
 public:
  using BadInput::BadInput;
};

/// The fronts of a run directory's done trials. A default `over` comes from what the run's
/// spec sweeps. Throws data::QueryError for a request that does not fit the run, ParetoError
/// when no done trial has every objective, data::StorageError for an unreadable database.
ParetoResult ComputeParetoOf(RunDir& dir, ParetoRequest request);

/// Replaces analysis `name` in the run's pareto table with this result; returns the rows stored.
std::size_t StorePareto(const RunDir& dir, const ParetoResult& r, const std::string& name);

}  // namespace homeo::engine
