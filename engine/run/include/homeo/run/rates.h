#pragma once
// Step rates of trial kinds on one machine (docs/performance.md "Cost estimates"): what
// `homeo bench --calibrate` measures and stores, and what `homeo plan`, the ETA of `homeo run`
// and `homeo slurm` estimate a study's cost from. Without a calibration the built-in nominal
// rates stand in (measured on the reference machine kind at this model version).

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "homeo/spec/spec.h"

namespace homeo::engine {

/// Control steps per second of one trial on one thread, by "robot/controller/model" (a model of
/// "-" for controllers without one), with whole-trial recording as a study does it.
struct RateTable {
  std::map<std::string, double> rates;
  /// Rate of all cores together ÷ (cores × one thread's rate), measured on the rover.
  double parallel_efficiency = 0.9;
  int cores = 0;         ///< of the machine measured (0: not measured)
  std::string source;    ///< "nominal" or the file it was read from
  std::string measured;  ///< when (UTC, ISO 8601), empty for nominal
  std::string host;      ///< where
  std::string homeo;     ///< version and commit that measured
  std::string model_version;

  /// The rate of this combination: exact, else the same robot and controller with any model's
  /// slowdown from the nominal table, else the nominal rate.
  double Rate(const std::string& robot, const std::string& controller, const std::string& model) const;
  bool Calibrated() const { return source != "nominal"; }
};

/// The built-in rates: `homeo bench --calibrate` on the reference machine kind (docs/performance.md).
const RateTable& NominalRates();

/// Where the calibration lives: $HOMEO_RATES, else $XDG_CONFIG_HOME/homeo/rates.toml, else
/// ~/.config/homeo/rates.toml.
std::filesystem::path DefaultRatesPath();

/// The text of a rates file (BadInput when it is missing or unreadable).
std::string ReadRatesFile(const std::filesystem::path& path);
/// Reads a rates file (BadInput when it is missing or malformed).
RateTable LoadRates(const std::filesystem::path& path);
/// Parses the text of a rates file; `source` names it in errors and becomes the table's source.
RateTable ParseRates(const std::string& text, const std::string& source);
/// This machine's rates: the calibration at DefaultRatesPath() when there is one (and it was
/// measured at this model version), else NominalRates().
RateTable LocalRates();
/// What of `t` a cost ratio depends on: "nominal" for rates equal to the built-in ones, else a
/// hash of its rates (16 hex digits). Tables with one fingerprint split a plan alike.
std::string RatesFingerprint(const RateTable& t);
/// Writes `t` to `path` (atomically, creating the directory).
void SaveRates(const RateTable& t, const std::filesystem::path& path);

/// The table the shards of a plan are dealt with (shard.h, docs/cluster.md "Shards"): the
/// built-in nominal rates, or a rates file's, kept with its text so a shard's directory and a
/// cluster submission can hold a copy of it.
struct SplitRates {
  RateTable table = NominalRates();
  std::string fingerprint = "nominal";  ///< RatesFingerprint(table)
  std::string text;                     ///< the rates file as read; empty for the nominal rates
  bool Nominal() const { return fingerprint == "nominal"; }
};
/// A rates file to split shards by (`homeo run --shard I/N --rates FILE`, `homeo slurm`):
/// BadInput when it is missing or malformed, was measured at another model version than this
/// homeo's (its ratios describe other code), or holds no rates.
SplitRates LoadSplitRates(const std::filesystem::path& path);
/// For messages: "the nominal rates", or "the rates measured WHEN on HOST (FILE, fingerprint F)".
std::string SplitRatesText(const SplitRates& s);

/// The trial's kind as a rate key "robot/controller/model".
std::string RateKey(const Trial& trial);
/// Control steps of the trial (a learning run: episodes × RL steps × control periods per step).
double TrialSteps(const Trial& trial, const StudySettings& study);
/// Estimated core-seconds of the trial at `rates`.
double EstimatedSeconds(const Trial& trial, const StudySettings& study, const RateTable& rates);

/// A study's estimated cost: core-seconds in all, the longest trial, and the wall time on
/// `threads` threads (at the table's parallel efficiency, never below the longest trial).
struct CostEstimate {
  double core_seconds = 0, longest = 0, wall_seconds = 0;
  int threads = 1;
};
CostEstimate EstimateCost(const std::vector<Trial>& trials, const StudySettings& study, const RateTable& rates,
                          int threads);

}  // namespace homeo::engine
