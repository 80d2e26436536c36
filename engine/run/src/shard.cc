#include "homeo/run/shard.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "homeo/robots/physics.h"

namespace homeo::engine {
namespace {

/// Control steps per second of one trial on one core, by robot kind: `homeo bench` rows
/// "trial <kind>, 1 thread" on the development machine (docs/cluster.md). Only their ratios
/// matter for balancing.
double NominalRate(const std::string& robot) {
  static const std::map<std::string, double> rates = {
      {"toy1d", 3.0e6},  {"pendulum", 5.5e5}, {"rover", 6.0e4},
      {"sphere", 2.0e5}, {"hexapod", 1.5e4},  {"wentelteefje", 2.0e4},
  };
  const auto it = rates.find(robot);
  return it == rates.end() ? 1.0e5 : it->second;
}

/// How much slower a trial runs with this model kind than with the default linear model.
double ModelSlowdown(const std::string& model) {
  static const std::map<std::string, double> slow = {{"lwr", 40.0}, {"rtrl", 2.0}, {"esn", 1.1}};
  const auto it = slow.find(model);
  return it == slow.end() ? 1.0 : it->second;
}

}  // namespace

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

double EstimatedCost(const Trial& trial, const StudySettings& study) {
  double steps = study.duration / robots::kControlPeriod;
  if (trial.config.task) {
    const EpisodeRules r = trial.config.task->Rules();
    steps = static_cast<double>(r.episodes) * static_cast<double>(r.steps) * r.control_steps;
  }
  double slow = 1.0;
  if (auto it = trial.params.find("model.kind"); it != trial.params.end())
    if (auto s = std::get_if<std::string>(&it->second)) slow = ModelSlowdown(*s);
  return steps * slow / NominalRate(trial.config.robot_kind->name);
}

std::vector<int> AssignShards(const std::vector<Trial>& trials, const StudySettings& study, int count) {
  std::vector<double> cost(trials.size());
  for (std::size_t i = 0; i < trials.size(); ++i) cost[i] = EstimatedCost(trials[i], study);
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

void KeepShard(std::vector<Trial>& trials, const StudySettings& study, const Shard& shard) {
  const std::vector<int> of = AssignShards(trials, study, shard.count);
  std::vector<Trial> kept;
  for (std::size_t i = 0; i < trials.size(); ++i)
    if (of[i] == shard.index) kept.push_back(std::move(trials[i]));
  trials = std::move(kept);
}

}  // namespace homeo::engine
