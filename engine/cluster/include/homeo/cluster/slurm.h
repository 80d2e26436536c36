#pragma once
// Running a study on a Slurm cluster (docs/cluster.md): a job array whose task I runs shard I
// of N (`homeo run --shard I/N` in node-local scratch), and a merge job that runs after all
// tasks. Everything homeo keeps of it is in DIR/slurm/: the frozen spec, the two sbatch
// scripts, the manifest (what was submitted), and the tasks' logs. No daemon of ours: Slurm
// schedules, homeo only writes scripts and calls sbatch and squeue. The shards are split by this
// machine's calibration when it has one (copied to DIR/slurm/rates.toml and given to every task
// with --rates), else by the nominal rates.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/run/merge.h"
#include "homeo/run/study.h"

namespace homeo::engine {

/// Slurm's default MaxArraySize is 1001: array indices 0..1000.
inline constexpr int kMaxArrayTasks = 1000;

/// What `homeo slurm` was asked for.
struct SlurmRequest {
  std::string spec_path;  ///< may be empty with resubmit (the frozen spec is used)
  std::filesystem::path out;
  int tasks = 0;     ///< shards N (0: chosen from the plan's estimated cost)
  int parallel = 0;  ///< at most this many tasks at once (0: no limit)
  int cpus_per_task = 1;
  std::string time;  ///< sbatch --time (empty: the partition's default)
  std::string partition, account;
  std::string extra_sbatch;      ///< more sbatch options, white-space separated
  std::string scratch = "auto";  ///< homeo run --scratch of every task
  /// Split the shards by the rate table in this file (empty: this machine's calibration when
  /// there is one, else the nominal rates). A resubmission keeps the first submission's table.
  std::string rates_file;
  int signal_seconds = 300;       ///< SIGTERM this long before the time limit
  double grace_seconds = 20;      ///< homeo run --grace of every task (below Slurm's KillWait, 30 s)
  double publish_every = 300;     ///< homeo run --publish-every of every task
  bool retry_failed = false;      ///< failed trials run again (this submission only)
  bool resubmit = false;          ///< submit only the shards with trials not done
  bool dry_run = false;           ///< print the scripts, submit nothing, write nothing
  std::string homeo;              ///< absolute path of the homeo program the tasks run
  std::string sbatch = "sbatch";  ///< the sbatch and squeue programs (tests: a path)
  std::string squeue = "squeue";
};

/// One `sbatch` of the array and its merge job.
struct SlurmSubmission {
  std::string array_job, merge_job;  ///< job ids (empty in a dry run)
  std::vector<int> shards;           ///< array indices submitted
  std::string at;                    ///< UTC time of submission
};

/// DIR/slurm/manifest.toml: the cluster run as submitted.
struct SlurmManifest {
  std::string study, spec_hash, model_version;
  int key_version = 1;  ///< of the shards' trial keys (a manifest without one: 1, spec.h kKeyVersion)
  int tasks = 0;
  std::vector<std::int64_t> trials;  ///< per shard
  /// The table the shards are split by: "nominal", or the fingerprint of the calibration copied
  /// to DIR/slurm/rates.toml; where it was read from, when and where it was measured.
  std::string rates_fingerprint = "nominal", rates_source, rates_measured, rates_host;
  SlurmRequest options;  ///< the sbatch options used (spec_path, out unused)
  std::vector<SlurmSubmission> submissions;
};

/// What `homeo slurm` did (or, in a dry run, would do).
struct SlurmResult {
  std::filesystem::path dir;
  SlurmManifest manifest;
  SlurmSubmission submission;  ///< empty shards: nothing to submit (resubmit found every shard complete)
  std::string array_script, merge_script;
  std::string array_command, merge_command;  ///< the sbatch command lines
  double core_hours = 0;                     ///< estimated (the split's calibration, else this machine's, else nominal)
  SplitRates split;                          ///< the table the shards are split by
  std::filesystem::path rates_copy;          ///< DIR/slurm/rates.toml that every task is given (empty: nominal)
};

/// Writes DIR/slurm/ and submits (or, with dry_run, only builds the scripts). Throws BadInput for
/// bad options or a spec that differs from the frozen one on resubmit, data::StorageError when
/// files cannot be written, SlurmError when sbatch fails.
SlurmResult SubmitSlurm(const SlurmRequest& request);

/// sbatch or squeue failed (message: the command and what it printed).
class SlurmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The manifest of DIR, if DIR was submitted with `homeo slurm` (BadInput if unreadable).
std::optional<SlurmManifest> ReadSlurmManifest(const std::filesystem::path& dir);
/// DIR/shards/I.
std::filesystem::path ShardDir(const std::filesystem::path& dir, int index);

/// The progress of one shard of a cluster run, from its (published) directory.
struct ShardProgress {
  int index = 0;
  std::int64_t trials = 0;  ///< planned
  bool started = false;     ///< its directory has a database
  data::StatusCounts counts;
  std::string updated;  ///< UTC time its database was last written
};
std::vector<ShardProgress> ReadShardProgress(const std::filesystem::path& dir, const SlurmManifest& manifest);

/// The default shard count: enough tasks that each has about an hour of work (half the time
/// limit when one is given) on its CPUs at `rates`, at most one per trial and kMaxArrayTasks.
int ChooseTaskCount(const std::vector<Trial>& trials, const StudySettings& study, const SlurmRequest& request,
                    const RateTable& rates = LocalRates());

/// The text of the sbatch scripts (exposed for tests). `rates_file`: given to every task with
/// --rates (empty: none, the nominal split).
std::string ArrayScript(const SlurmRequest& request, const std::string& study, int tasks,
                        const std::vector<int>& shards, const std::filesystem::path& rates_file = {});
std::string MergeScript(const SlurmRequest& request, const std::string& study);

}  // namespace homeo::engine
