#pragma once
// `homeo check`: the claims of a study ([[claim]], docs/claims.md) evaluated on a run's results.
// Each claim's SQL runs on the read-only connection of the run directory; the values are
// aggregated per group (mean and 95 % t interval), and the claim's relation is tested with a
// 95 % interval (Spearman's ρ by Fisher z, Welch for differences). Prints nothing.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "homeo/report/document.h"
#include "homeo/run/run_dir.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {

enum class ClaimStatus {
  kPass,
  kFail,
  kMissing,  ///< too few values to decide: neither passed nor failed
  kError,    ///< the claim's SQL failed or returned rows of the wrong shape (the user's input)
};

/// "PASS", "FAIL", "MISSING" or "ERROR".
std::string ClaimStatusText(ClaimStatus s);

/// One measured quantity of a claim with its 95 % interval: a group's mean (range), ρ
/// (increasing, decreasing) or a group's difference mean(A) − mean(B) (greater, less).
struct ClaimMeasure {
  std::string group;    ///< the group's value as text ("" when the query has one column)
  std::size_t n = 0;    ///< values (range), rows (ρ) or values of A
  std::size_t n_b = 0;  ///< greater, less: values of B
  double estimate = 0, low = 0, high = 0;
  bool enough = true;  ///< false: too few values for an interval (estimate only, if any)
};

struct ClaimResult {
  ClaimSpec claim;
  ClaimStatus status = ClaimStatus::kMissing;
  std::string why;  ///< for FAIL, MISSING and ERROR: the reason in words; for PASS: what held
  std::vector<ClaimMeasure> measures;
  std::size_t nulls = 0;  ///< rows skipped because the value (or the group) was NULL
};

/// Evaluates `claims` on the run directory `dir` (opened read-only). A claim whose SQL fails is
/// a result with status kError; throws RunDirError for a directory that is not a run, and
/// data::StorageError when the results database cannot be opened.
std::vector<ClaimResult> EvaluateClaims(const std::filesystem::path& dir, const std::vector<ClaimSpec>& claims);
/// The same on a run directory already open.
std::vector<ClaimResult> EvaluateClaims(RunDir& dir, const std::vector<ClaimSpec>& claims);

/// The measured values as text: "0.0: 0.52 [0.48, 0.56] (n 4); 1.0: ...", "ρ = −0.83 [−0.95, −0.51] (n 12)",
/// "A − B = 0.12 [0.05, 0.19] (n 6, 6)".
std::string MeasuredText(const ClaimResult& r);

/// The claims table of `homeo check` and of the report: name, source, statement, relation, measured
/// (95 % CI), result, why.
DocTable ClaimTable(const std::vector<ClaimResult>& results);

/// The results as a JSON array (numbers as numbers, for scripts).
std::string ClaimsJson(const std::vector<ClaimResult>& results);

}  // namespace homeo::engine
