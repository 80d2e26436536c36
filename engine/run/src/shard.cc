#include "homeo/run/shard.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "homeo/run/rates.h"

namespace homeo::engine {

std::string Shard::Text() const { return std::to_string(index) + "/" + std::to_string(count); }

Shard ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  auto number = [&](const std::string& s, const char* what) {
    std::size_t used = 0;
    long v = -1;
    try {
      v = std::stol(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (s.empty() || used != s.size() || v < 0 || v > 1000000)
      throw BadInput("--shard \"" + text + "\": " + what + " must be a whole number (I/N, 0 <= I < N)");
    return static_cast<int>(v);
  };
  if (slash == std::string::npos) throw BadInput("--shard \"" + text + "\" must be I/N, e.g. 0/4");
  Shard s;
  s.index = number(text.substr(0, slash), "I");
  s.count = number(text.substr(slash + 1), "N");
  if (s.count < 1) throw BadInput("--shard \"" + text + "\": N must be at least 1");
  if (s.index >= s.count) throw BadInput("--shard \"" + text + "\": I must be below N (shards are 0 to N-1)");
  return s;
}

double EstimatedCost(const Trial& trial, const StudySettings& study, const RateTable& rates) {
  return EstimatedSeconds(trial, study, rates);
}

std::vector<int> AssignShards(const std::vector<Trial>& trials, const StudySettings& study, int count,
                              const RateTable& rates) {
  std::vector<double> cost(trials.size());
  for (std::size_t i = 0; i < trials.size(); ++i) cost[i] = EstimatedCost(trials[i], study, rates);
  std::vector<std::size_t> order(trials.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (cost[a] != cost[b]) return cost[a] > cost[b];
    return trials[a].key < trials[b].key;
  });
  std::vector<double> load(static_cast<std::size_t>(std::max(count, 1)), 0.0);
  std::vector<int> shard(trials.size(), 0);
  for (std::size_t i : order) {
    const auto best = std::min_element(load.begin(), load.end());  // the first of equal loads
    shard[i] = static_cast<int>(best - load.begin());
    *best += cost[i];
  }
  return shard;
}

void KeepShard(std::vector<Trial>& trials, const StudySettings& study, const Shard& shard, const RateTable& rates) {
  const std::vector<int> of = AssignShards(trials, study, shard.count, rates);
  std::vector<Trial> kept;
  for (std::size_t i = 0; i < trials.size(); ++i)
    if (of[i] == shard.index) kept.push_back(std::move(trials[i]));
  trials = std::move(kept);
}

}  // namespace homeo::engine
