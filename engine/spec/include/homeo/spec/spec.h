#pragma once
// Study specs: TOML in, validated plain structs out, expanded into a deterministic trial table.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "homeo/kinds/fields.h"
#include "homeo/kinds/registry.h"

namespace homeo::engine {

/// Where a value was written.
struct SourceLoc {
  std::string file;
  int line = 0;
  int column = 0;
  std::string Str() const;  ///< "file:line:column"
};

/// Bad user input (a spec, a command's argument, a directory that cannot be used): the command
/// line tool exits with 2 and prints the message.
class BadInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A bad spec, with its location: "file:line:column: key: expected ..., found ...".
class SpecError : public BadInput {
 public:
  using BadInput::BadInput;
};

/// An assignment path = value from the spec (base sections, a variant's `set`, a sweep value).
struct Assignment {
  std::string path;
  Value value;
  SourceLoc loc;        ///< where the key is written (unknown-key errors point here)
  SourceLoc value_loc;  ///< where the value is written (type and range errors point here)
};

/// One swept parameter: its path and its list of values.
struct SweepAxis {
  std::string path;
  std::vector<Assignment> values;
  SourceLoc loc;
};

/// A sub-sweep with its own fixed values, grid and zip.
struct Variant {
  std::string name;
  std::vector<Assignment> set;
  std::vector<SweepAxis> grid;
  std::vector<SweepAxis> zip;
  SourceLoc loc;
};

/// [study] settings. They are part of every trial's identity but are not sweepable.
struct StudySettings {
  std::string name;
  std::int64_t seed = 1;
  std::int64_t repetitions = 1;
  double duration = 60.0;             ///< simulated seconds per trial
  double warmup = 0.0;                ///< simulated seconds excluded from metrics
  std::int64_t record_every = 1;      ///< control steps between trajectory rows
  std::int64_t snapshot_every = 100;  ///< control steps between parameter snapshots
  std::string description;
};

/// One plot of `homeo report` ([[report.plot]]).
struct PlotSpec {
  std::string kind;                ///< line, scatter, pareto, heatmap or path
  std::string x;                   ///< parameter or metric; path plots: a trajectory series or "t"
  std::vector<std::string> y;      ///< one name (path plots: one or more series)
  std::string z;                   ///< heatmap: the metric coloured
  std::vector<std::string> group;  ///< parameters whose values split the data into curves / panels
  std::string aggregate = "mean";  ///< mean or median of the repetitions (line, heatmap); "none": every trial
  std::string where;               ///< SQL condition on the results view
  std::string trial;               ///< path plots: this trial's key (default: the first done one per group)
  std::string title;
  std::string x_sense = "min", y_sense = "max";  ///< pareto plots: the objectives' directions
  bool log_x = false, log_y = false;
  bool cells = false;  ///< path plots: shade the coverage cells the robot visited
  /// Path plots: x is periodic with this period (an angle wrapped to ±π: 2π); the line breaks where
  /// it wraps instead of crossing the plot. 0: not periodic. Set by a kind's default plot.
  double x_period = 0.0;
  SourceLoc loc;
};

/// [report]: what `homeo report` draws.
struct ReportSettings {
  std::vector<PlotSpec> plots;
  bool defaults = true;  ///< also draw the default plots (default: only if no plot is declared)
};

/// One [[claim]]: what the thesis says about a figure, in words and as a test `homeo check` runs
/// on a run's results (docs/claims.md). Claims are analysis, not parameters: they never enter a
/// trial's key or the plan.
struct ClaimSpec {
  std::string name;                ///< unique in the study, [a-z0-9_-]+
  std::string source;              ///< the thesis reference ("Fig 4.5", "Sec 3.2")
  std::string statement;           ///< the thesis's statement, in words
  std::string query;               ///< read-only SQL: rows (group, value) or (value)
  std::string query_b;             ///< greater/less: the other side, of the same shape
  std::string relation;            ///< range, increasing, decreasing, greater or less
  std::optional<double> min, max;  ///< range: bounds of every group's mean (at least one)
  SourceLoc loc;
};

/// One [[table]]: a table of the study's results for its reproduction page (`homeo
/// reproduction`, docs/reproduction.md): a read-only SQL statement whose columns and rows are
/// shown as they come. Analysis, not parameters: never part of a trial key.
struct TableSpec {
  std::string name;   ///< unique in the study, [a-z0-9_-]+
  std::string title;  ///< the table's heading
  std::string query;  ///< read-only SQL
  std::string note;   ///< a line under the table (optional)
  SourceLoc loc;
};

/// A parsed, validated spec.
struct Spec {
  std::string file;  ///< path as given
  std::string text;  ///< file contents
  std::string hash;  ///< content hash of text (16 hex digits)
  StudySettings study;
  std::vector<Assignment> base;  ///< robot.*, controller.*, model.* as written
  std::vector<SweepAxis> grid;
  std::vector<SweepAxis> zip;
  std::vector<Variant> variants;
  SourceLoc sweep_loc;  ///< the [sweep] table (size errors point here)
  ReportSettings report;
  std::vector<ClaimSpec> claims;
  std::vector<TableSpec> tables;
};

/// A trial's robot, controller and model as typed configurations of their kinds, bound once
/// when the plan is expanded (shared by the repetitions of a parameter point).
struct TrialConfig {
  std::shared_ptr<const RobotKind> robot_kind;
  std::shared_ptr<const RobotConfig> robot;
  std::shared_ptr<const ControllerConfig> controller;
  std::shared_ptr<const ModelConfig> model;  ///< null for controllers without a model
  std::shared_ptr<const TaskConfig> task;    ///< a learning run's task; null for other trials
};

/// One trial of the expanded table.
struct Trial {
  std::string key;     ///< content hash (16 hex digits)
  std::uint64_t seed;  ///< derived from (study seed, key), < 2^63
  int point;           ///< parameter point index in expansion order
  int repetition;
  ParamSet params;                 ///< the resolved parameters (for keys, storage and display)
  std::vector<std::string> swept;  ///< paths that vary in this study (for display)
  TrialConfig config;              ///< the same parameters, typed
};

/// Parses and validates a spec file. Throws SpecError.
Spec ParseSpecFile(const std::string& path);
/// Parses spec text (`file` is used in messages).
Spec ParseSpecText(const std::string& text, const std::string& file);

/// How trial keys are computed (docs/storage.md "Trial keys"). Version 2 (this homeo's): a
/// parameter or study setting at its default does not enter the key, so a key added later with a
/// default that keeps today's behaviour changes no key and no seed. Version 1 (homeo 0.x before
/// 2026-12-25): every resolved parameter entered, defaults included. A run directory keeps the
/// version it was made with (meta `key_version`, absent: 1).
inline constexpr int kKeyVersion = 2;

/// Expands a spec into its trial table, resolving defaults and validating every point, with trial
/// keys of `key_version` (1 or 2). Throws SpecError (with the location of the offending value) or
/// if the table exceeds max_trials.
std::vector<Trial> Expand(const Spec& spec, std::int64_t max_trials = 100000, int key_version = kKeyVersion);

/// The canonical text a trial key of version 2 hashes for one parameter point (without the
/// repetition line): the study settings and parameters that differ from their defaults, one
/// `path=value` line each in path order, then the model version. For tests and `homeo plan`.
std::string CanonicalPoint(const Spec& spec, const ParamSet& params);

/// " (did you mean "x"?)" for the closest of `candidates` by edit distance, or "" if none is close.
std::string Suggest(const std::string& word, const std::vector<std::string>& candidates);

/// Every path some trial of the spec sweeps (the union of the trials' `swept`), sorted.
std::vector<std::string> SweptPaths(const Spec& spec);

/// The parameters of a trial as a JSON object.
std::string ParamsJson(const ParamSet& p);
/// 64-bit content hash as 16 hex digits.
std::string HashHex(const std::string& s);

}  // namespace homeo::engine
