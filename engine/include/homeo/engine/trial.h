#pragma once
// Running one trial: world + controller + metric accumulators, recording into chunks.

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/core/rng.h"
#include "homeo/engine/spec.h"
#include "homeo/robots/world.h"

namespace homeo::engine {

/// Receives a trial's trajectory as it is produced (the single writer behind a queue).
class TrajectorySink {
 public:
  virtual ~TrajectorySink() = default;
  virtual void Open(const std::string& key, const std::vector<data::SeriesSpec>& series,
                    const data::TrajectoryAttributes& attrs) = 0;
  virtual void Chunk(const std::string& key, data::TrajectoryChunk&& chunk) = 0;
  /// Ends the trial: final chunk, then its record (done or failed).
  virtual void Finish(const std::string& key, data::TrajectoryChunk&& last,
                      data::TrialRecord&& record) = 0;
  /// The trial was interrupted: drop its file, leave it pending.
  virtual void Abandon(const std::string& key) = 0;
};

/// Options of one trial run that are not trial parameters.
struct TrialOptions {
  const StudySettings* study = nullptr;
  std::size_t chunk_rows = 4096;               ///< rows per chunk handed to the sink
  const std::atomic<bool>* abort = nullptr;    ///< when set, the trial stops and is abandoned
  bool record = true;                          ///< false: no trajectory (benchmarks)
};

/// Outcome of RunTrial.
struct TrialRun {
  data::TrialRecord record;
  bool interrupted = false;
  std::int64_t steps = 0;
};

/// The world of a trial's parameters (robot.*), drawing its noise from rng.
std::unique_ptr<robots::World> MakeWorld(const ParamSet& p, Rng& rng);

/// The coverage grid of a mobile robot's arena: n × n cells over [−half, half]².
struct CoverageGrid {
  double half = 0;
  int cells = 0;
};
/// The grid the coverage metric of these parameters uses (none for toy1d and pendulum).
std::optional<CoverageGrid> CoverageGridOf(const ParamSet& p);

/// Metric names a world kind reports (all kinds report pred_error).
std::vector<std::string> MetricNames(const std::string& robot_kind);

/// Runs one trial to its end (or failure, or abort). Deterministic in (trial, study settings).
/// The sink may be null (nothing recorded).
TrialRun RunTrial(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink);

/// Relative path of a trial's trajectory file inside the run directory.
std::string TrajectoryPath(const std::string& key);

}  // namespace homeo::engine
