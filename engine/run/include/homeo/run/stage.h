#pragma once
// Running in node-local scratch (docs/cluster.md "Scratch"): the live run directory (the WAL
// database, trajectories being written) lives in scratch, and its committed state is published
// to the real output directory, every file arriving whole by rename, the database last.

#include <filesystem>
#include <string>

#include "homeo/run/run_dir.h"

namespace homeo::engine {

/// Where a run whose output is `out` works: "" or "none": in `out` itself; "auto": in
/// node-local scratch ($HOMEO_SCRATCH, $SLURM_TMPDIR, $TMPDIR or /tmp, the first that is a
/// directory on a local filesystem) if `out` is on a network filesystem, else in `out`; any
/// other text: that directory. Returns the scratch directory, or empty for "in `out`".
/// BadInput when "auto" finds no local scratch or a given one does not exist.
std::filesystem::path ResolveScratch(const std::string& scratch, const std::filesystem::path& out);

/// Fills an empty stage with what the published directory `out` holds (its database and the
/// trajectories of its ended trials), so the run in the stage resumes where `out` stopped.
void SeedStage(RunDir& out, const std::filesystem::path& stage);

/// Publishes the committed state of the run directory `stage` into `out`: a snapshot of the
/// database (rollback-journal mode, one file), the trajectories of its ended trials that `out`
/// lacks (or holds with another size), the spec, a shard's rate table; every file copied to a temporary name and
/// renamed, the database last, so `out` is consistent at every moment.
void Publish(const std::filesystem::path& stage, RunDir& out);

}  // namespace homeo::engine
