#pragma once
// Running a study: plan → run directory → TBB pool → single writer → SQLite/HDF5.

#include <cstdint>
#include <string>

namespace homeo::engine {

/// Exit codes of the homeo command.
enum ExitCode : int {
  kExitOk = 0,
  kExitError = 1,        ///< storage or internal error
  kExitBadInput = 2,     ///< bad spec or command line
  kExitTrialsFailed = 3, ///< finished, some trials failed
  kExitInterrupted = 130,
};

struct RunOptions {
  std::string program = "homeo";  ///< how the user invoked homeo (for the hints it prints)
  std::string spec_path;
  std::string out_dir;          ///< empty: runs/<study name>
  int threads = 0;              ///< 0: all cores
  std::int64_t max_trials = 100000;
  bool retry_failed = false;
  bool quiet = false;           ///< no progress output
  double grace_seconds = 10.0;  ///< after a first SIGINT/SIGTERM, running trials get this long
};

/// Runs (or continues) a study; returns the process exit code. Prints progress to stderr.
int RunStudy(const RunOptions& opt);

/// True if `dir` is a homeo run directory; otherwise prints why not (one line) and returns false.
bool CheckRunDirectory(const std::string& dir);

/// `homeo status DIR`.
int PrintStatus(const std::string& dir);

/// `homeo plan SPEC`.
int PrintPlan(const std::string& spec_path, int rows, std::int64_t max_trials);

/// `homeo query DIR SQL` (read-only connection), format "table", "csv" or "json".
int RunQuery(const std::string& dir, const std::string& sql, const std::string& format);

}  // namespace homeo::engine
