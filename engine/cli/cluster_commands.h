#pragma once
// The cluster commands of the homeo command line, `homeo slurm` and `homeo merge`, and the
// shard table of `homeo status` (docs/cluster.md).

#include <filesystem>
#include <string>
#include <vector>

#include "homeo/cluster/slurm.h"

namespace homeo::cli {

/// `homeo merge DIR [SHARD_DIR...]`: options, merge, what it took, exit code.
int MergeMain(const std::vector<std::string>& args);
/// `homeo slurm SPEC --out DIR [...]`: options, submission, the job ids and how to watch them.
int SlurmMain(const std::vector<std::string>& args);
/// The shards of a cluster run (DIR/slurm/manifest.toml) and their progress, as a table.
void PrintShards(const std::filesystem::path& dir, const engine::SlurmManifest& manifest);

}  // namespace homeo::cli
