#pragma once
// `homeo merge`: folds shard directories into one run directory, by trial key (docs/cluster.md
// "Merge").

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/run/run_dir.h"

namespace homeo::engine {

/// What one shard directory held and gave.
struct ShardMerge {
  std::filesystem::path dir;
  std::optional<Shard> shard;       ///< as the directory records it (none: a whole run)
  data::StatusCounts counts;        ///< its trials by status
  std::int64_t taken = 0;           ///< trials whose outcome the merged directory took from it
  std::int64_t new_trials = 0;      ///< trials the merged directory did not know before
  std::vector<std::string> broken;  ///< ended trials left out: their trajectory is missing or short
  bool unlocked = false;            ///< its filesystem has no locks: a homeo still running there went unseen
};

struct MergeReport {
  std::filesystem::path dir;
  std::vector<ShardMerge> shards;
  data::StatusCounts merged;  ///< the merged directory's trials by status, after the merge
  int shard_count = 0;        ///< N, when every shard given is one of N (else 0)
  std::vector<int> missing;   ///< shard indices of 0..N-1 that were not given
};

/// Folds the shard directories into `dest` (created if needed; locked while merging). Every
/// shard must be of the spec and model version of the first (and of `dest`, if it holds a run):
/// a RunDirError names the one that is not, before anything is changed. Per trial key, an ended
/// trial of a shard is taken when `dest` lacks it, has it pending, or has it failed where the
/// shard has it done: its rows are copied and its trajectory hard-linked (copied across
/// filesystems) into `dest/trajectories`. Shards stay as they were, so they remain resumable.
/// Merging the same shards again changes nothing. The merged database is built beside (or, on
/// a network filesystem, in local temporary space) and renamed into place whole.
MergeReport MergeShards(const std::filesystem::path& dest, const std::vector<std::filesystem::path>& shards);

}  // namespace homeo::engine
