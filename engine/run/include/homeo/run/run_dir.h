#pragma once
// The run directory: its layout, its lock and its recovery. Every path inside a run directory
// is made here (nothing else joins "results.sqlite" or "study.toml" onto a path).
//
//   DIR/study.toml            the spec as last submitted (every version is in the specs table)
//   DIR/results.sqlite        trials, parameters, metrics, events, pareto (docs/schema.md)
//   DIR/trajectories/KEY.h5   one HDF5 file per trial, written as KEY.h5.tmp then renamed
//   DIR/.lock                 flock held by the writing homeo process, holding its PID
//   DIR/rates.toml            a shard split by a calibration: a copy of its rate table
//   DIR/slurm/, DIR/shards/   a study run on a cluster: scripts, manifest, logs; its shards
//                             (docs/cluster.md)

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/run/shard.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {

/// A directory that cannot be used as asked (not a run directory, someone else's, in use):
/// bad input, the message says why.
class RunDirError : public BadInput {
 public:
  using BadInput::BadInput;
};

/// What a run directory holds against a plan, found by RunDir::Reconcile.
struct Reconciliation {
  bool spec_changed = false;                           ///< a different spec was registered here before
  std::int64_t added = 0, removed = 0, unchanged = 0;  ///< trials against the previous plan
  std::size_t removed_temporaries = 0;                 ///< leftover *.tmp trajectory files deleted
  std::vector<std::string> broken;      ///< done trials whose trajectory is missing or short: pending again
  std::set<std::string> done;           ///< done trials with a sound trajectory
  std::set<std::string> failed_before;  ///< trials that failed in an earlier run
  std::int64_t kept_checkpoints = 0;    ///< learning runs that resume from a checkpoint
};

class RunDir {
 public:
  /// Opens (creating if needed) `dir` for a run of `spec`: refuses a path that is not a
  /// directory, a non-empty directory that is not a run directory, and a directory whose lock
  /// another process holds (RunDirError, naming its PID); then takes the lock, writes the spec
  /// snapshot and opens the results database for writing (data::StorageError on failure).
  static RunDir OpenForWriting(const std::filesystem::path& dir, const Spec& spec);
  /// Opens an existing run directory for reading (status, query, pareto, report). The results
  /// database is opened on first use of db().
  static RunDir OpenReadOnly(const std::filesystem::path& dir);
  /// Opens (creating if needed) `dir` as the target of copies made elsewhere (a run in scratch
  /// publishing into it, a merge): the same refusals and lock as OpenForWriting, but no spec
  /// snapshot, no database connection and no network filesystem refusal (nothing live is kept
  /// there: every file arrives whole by rename).
  static RunDir OpenAsTarget(const std::filesystem::path& dir);
  /// The default directory of a study: runs/<name>.
  static std::filesystem::path DefaultFor(const Spec& spec);

  RunDir(RunDir&&) noexcept;
  RunDir& operator=(RunDir&&) = delete;  // would release the lock before closing the database
  ~RunDir();

  const std::filesystem::path& path() const { return dir_; }
  /// Opened for writing or as a target on a filesystem without locks (ENOLCK): nothing keeps a
  /// second homeo out.
  bool Unlocked() const;
  std::filesystem::path Results() const;                           ///< DIR/results.sqlite
  std::filesystem::path SpecFile() const;                          ///< DIR/study.toml
  std::filesystem::path RatesFile() const;                         ///< DIR/rates.toml
  std::filesystem::path Trajectories() const;                      ///< DIR/trajectories
  std::filesystem::path Checkpoints() const;                       ///< DIR/checkpoints (learning runs)
  std::filesystem::path Trajectory(const std::string& key) const;  ///< DIR/trajectories/KEY.h5
  /// A trial's trajectory file relative to the run directory (as stored in the trials table).
  static std::string TrajectoryName(const std::string& key);

  /// The spec stored in the directory (SpecError if it does not parse).
  Spec StoredSpec() const;
  /// The results database: the write connection of a directory opened for writing, else a
  /// read-only one (opened on first use).
  data::ResultsDb& db();
  /// A new write connection (for `homeo pareto`, which stores its own table).
  data::ResultsDb OpenWriterConnection() const;

  /// Registers `plan` (its spec and trials) and brings the directory in line with it: deletes
  /// leftover temporaries, marks done trials with a broken trajectory pending, and says what is
  /// done, what failed before and what changed since the previous plan.
  /// `shard`: the plan is that shard's trials, split at `split`; the directory records both
  /// (meta `shard`, meta `shard_rates` = the table's fingerprint, a calibration's copy in
  /// RatesFile()). A directory of another shard, of a whole run, or of this shard split by
  /// another table is refused (RunDirError).
  /// `key_version`: the version of the plan's trial keys, which must be this directory's
  /// (KeyVersion(); a new directory records it, meta `key_version`).
  Reconciliation Reconcile(const Spec& spec, const std::vector<Trial>& plan, const std::optional<Shard>& shard = {},
                           const SplitRates& split = {}, int key_version = kKeyVersion);
  /// Removes from Checkpoints() what no pending trial resumes from (temporaries, checkpoints of
  /// ended or removed trials, copies no checkpoint names); returns the checkpoints kept.
  std::int64_t CleanCheckpoints();
  /// The version of this directory's trial keys (spec.h kKeyVersion): meta `key_version`; a
  /// directory with trials but without it was made by a homeo of version-1 keys; an empty one
  /// takes this homeo's. RunDirError for a version this homeo does not know.
  int KeyVersion();
  /// KeyVersion() of `dir`, or this homeo's when `dir` is not a run directory yet.
  static int KeyVersionAt(const std::filesystem::path& dir);
  /// The table the split of `shard` was dealt with here, if the directory holds that shard: its
  /// copy in RatesFile(), or the nominal rates (also for a shard recorded before rates were).
  /// RunDirError when the copy is missing or is not the table recorded.
  std::optional<SplitRates> RecordedSplitRates(const Shard& shard);
  /// RunDirError when this directory holds `shard` split by a table other than `split`.
  void CheckSplit(const Shard& shard, const SplitRates& split);

  /// Whether a done trial's trajectory (relative to `dir`) opens as HDF5 and, when
  /// `expected_rows` >= 0, has that many rows; true for a trial without a trajectory.
  static bool SoundTrajectory(const std::filesystem::path& dir, const std::string& trajectory,
                              std::int64_t expected_rows);

 private:
  class Lock;
  explicit RunDir(std::filesystem::path dir);
  std::filesystem::path dir_;
  std::unique_ptr<Lock> lock_;
  std::optional<data::ResultsDb> db_;
};

}  // namespace homeo::engine
