#pragma once
// Shards of a plan (docs/cluster.md): `homeo run --shard I/N` runs the trials of shard I of N.
// The split is deterministic in the plan: trials are dealt, most expensive first (ties by key),
// each to the shard with the least estimated cost so far (ties to the lowest index), so shards
// are balanced by cost and every shard of one spec sees the same split.

#include <optional>
#include <string>
#include <vector>

#include "homeo/spec/spec.h"

namespace homeo::engine {

/// Shard `index` of `count` (0 <= index < count).
struct Shard {
  int index = 0;
  int count = 1;
  std::string Text() const;  ///< "I/N"
  bool operator==(const Shard& o) const { return index == o.index && count == o.count; }
};

/// Parses "I/N" (BadInput with what is wrong).
Shard ParseShard(const std::string& text);

/// A trial's estimated cost in core-seconds at the built-in nominal rates (rates.h): its control
/// steps (a learning run: episodes × RL steps × control periods per RL step) divided by the rate of
/// its robot, controller and model kinds (docs/cluster.md "Balancing"). Shards are dealt with these
/// fixed rates, so every machine computes the same split.
double EstimatedCost(const Trial& trial, const StudySettings& study);

/// The shard of every trial of the plan, by the rule above.
std::vector<int> AssignShards(const std::vector<Trial>& trials, const StudySettings& study, int count);

/// Keeps the trials of `shard` (in plan order).
void KeepShard(std::vector<Trial>& trials, const StudySettings& study, const Shard& shard);

}  // namespace homeo::engine
