#pragma once
// Shards of a plan (docs/cluster.md): `homeo run --shard I/N` runs the trials of shard I of N.
// The split is deterministic in the plan and a rate table: trials are dealt, most expensive first
// (ties by key), each to the shard with the least estimated cost so far (ties to the lowest
// index), so shards are balanced by cost and every shard of one spec and one table sees the same
// split. The table is the built-in nominal one unless the run is given a calibration (`--rates`).

#include <optional>
#include <string>
#include <vector>

#include "homeo/run/rates.h"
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

/// A trial's estimated cost in core-seconds at `rates` (rates.h): its control steps (a learning
/// run: episodes × RL steps × control periods per RL step) divided by the rate of its robot,
/// controller and model kinds (docs/cluster.md "Shards"). Every task of a sharded run deals with
/// the same table (the nominal one unless it is given one), so every machine computes the same split.
double EstimatedCost(const Trial& trial, const StudySettings& study, const RateTable& rates = NominalRates());

/// The shard of every trial of the plan, by the rule above, at `rates`.
std::vector<int> AssignShards(const std::vector<Trial>& trials, const StudySettings& study, int count,
                              const RateTable& rates = NominalRates());

/// Keeps the trials of `shard` (in plan order), split at `rates`.
void KeepShard(std::vector<Trial>& trials, const StudySettings& study, const Shard& shard,
               const RateTable& rates = NominalRates());

}  // namespace homeo::engine
