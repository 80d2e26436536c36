#pragma once
// Running a study: plan → run directory → TBB pool → single writer → SQLite/HDF5. The library
// prints nothing: it reports through a RunObserver and throws typed errors (BadInput and its
// kinds for input, data::StorageError for storage); the command line tool talks to the user.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "homeo/data/results_db.h"
#include "homeo/run/run_dir.h"
#include "homeo/run/shard.h"

namespace homeo::engine {

struct RunRequest {
  std::string spec_path;
  std::string out_dir;  ///< empty: runs/<study name>
  int threads = 0;      ///< 0: all cores
  std::int64_t max_trials = 100000;
  bool retry_failed = false;
  double grace_seconds = 10.0;  ///< after a stop request, running trials get this long
  std::optional<Shard> shard;   ///< run only this shard's trials (docs/cluster.md)
  /// With `shard`: split by the rate table in this file (LoadSplitRates). Empty: by the table the
  /// shard's directory recorded, else by the nominal rates. Refused without `shard`.
  std::string rates_file;
  /// Work in scratch and publish into the output directory (ResolveScratch: "", "none",
  /// "auto" or a directory).
  std::string scratch;
  double publish_every = 300;  ///< seconds between publications while a staged run goes on
  /// Learning runs checkpoint at episode boundaries at most this often (wall seconds; 0: after
  /// every episode), and when the run is asked to stop (docs/storage.md "Checkpoints").
  double checkpoint_every = 300;
};

/// What a run is about to do.
struct RunStart {
  std::string study;
  std::filesystem::path dir;
  std::int64_t total = 0;    ///< trials in the plan
  std::int64_t already = 0;  ///< done, or failed and not retried
  std::int64_t todo = 0;
  int threads = 0;
  Reconciliation reconciliation;
  std::optional<Shard> shard;
  SplitRates split;               ///< the table the shard was split by (nominal without a shard)
  int key_version = kKeyVersion;  ///< of the directory's trial keys (spec.h)
  std::filesystem::path stage;    ///< the scratch directory the run works in (empty: in `dir`)
};

/// Progress so far (trials finished by this run, simulated seconds, wall time).
struct RunProgress {
  std::int64_t total = 0, already = 0, todo = 0;
  std::int64_t done = 0, failed = 0;
  double sim_seconds = 0, elapsed = 0;
  /// Estimated core-seconds of this run's trials, in all and of those ended (rates.h: this
  /// machine's calibration, else nominal), and the seconds left: from the estimate until every
  /// thread has ended a trial, then from the rate at which the estimate is being worked off.
  double cost_total = 0, cost_done = 0, eta = 0;
};

struct RunSummary {
  std::filesystem::path dir;
  data::StatusCounts counts;  ///< of the whole directory, at the end
  bool interrupted = false;   ///< stopped by a stop request: resume later
  RunProgress progress;
};

/// Receives a run's events, on the thread that called RunStudy.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void Started(const RunStart&) {}
  /// About ten times a second while trials run.
  virtual void Progress(const RunProgress&) {}
  /// The first stop request arrived: no new trials; running ones get grace_seconds.
  virtual void Stopping(double /*grace_seconds*/) {}
  /// Every worker has stopped and the writer has stored what it could (also before an error).
  virtual void Ended(const RunProgress&) {}
  /// A staged run published its results into its output directory (`ok`), or could not (`why`;
  /// it tries again at the next publication and at the end).
  virtual void Published(bool /*ok*/, const std::string& /*why*/) {}
};

/// Asks a run to stop: no new trials, and after the grace time the running ones are abandoned
/// (they stay pending). Set from a signal handler or another thread.
struct StopToken {
  const std::atomic<int>* requests = nullptr;
  bool requested() const { return requests && requests->load() > 0; }
};

/// Runs (or continues) a study. Throws BadInput (bad spec, unusable directory) before anything
/// is created, data::StorageError if results cannot be stored.
RunSummary RunStudy(const RunRequest& request, RunObserver& observer, StopToken stop = {});

/// The plan of a spec file: its trials (SpecError for a bad spec).
struct Plan {
  Spec spec;
  std::vector<Trial> trials;
  int key_version = kKeyVersion;  ///< of the trials' keys (a version-1 run directory keeps its own)
};
Plan PlanStudy(const std::string& spec_path, std::int64_t max_trials);

/// Counts by status and the last failures of a run directory (read-only).
struct StatusReport {
  std::string study;
  data::StatusCounts counts;
  std::vector<data::FailureRow> last_failures;
  /// Learning runs with a checkpoint: key and the episode they go on with (docs/storage.md).
  std::vector<std::pair<std::string, std::int64_t>> checkpoints;
};
StatusReport ReadStatus(const std::filesystem::path& dir, int failures = 10);

/// One read-only SQL statement on a run directory's results (data::QueryError for bad SQL).
data::ResultsDb::Table QueryRun(const std::filesystem::path& dir, const std::string& sql);

}  // namespace homeo::engine
