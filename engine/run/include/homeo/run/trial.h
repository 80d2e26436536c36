#pragma once
// Running one trial: the world, controller and metrics of its typed configuration, stepped in
// the order sense → check → control → metrics → record → act, its trajectory recorded by a
// Recorder into a TrajectorySink.

#include <atomic>
#include <filesystem>
#include <cstdint>
#include <string>

#include "homeo/data/results_db.h"
#include "homeo/run/recorder.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {

/// Options of one trial run that are not trial parameters.
struct TrialOptions {
  const StudySettings* study = nullptr;
  std::size_t chunk_rows = 4096;             ///< rows per chunk handed to the sink
  const std::atomic<bool>* abort = nullptr;  ///< when set, the trial stops and is abandoned
  bool record = true;                        ///< false: no trajectory (benchmarks)
  /// Learning runs' checkpoints (RunDir::Checkpoints(); empty: none), written at episode
  /// boundaries at most every `checkpoint_every` wall seconds (0: after every episode), and
  /// when `stop` is set (then the run stops at that boundary and stays pending).
  std::filesystem::path checkpoints;
  double checkpoint_every = 300;
  const std::atomic<bool>* stop = nullptr;
};

/// Outcome of RunTrial.
struct TrialRun {
  data::TrialRecord record;
  bool interrupted = false;
  std::int64_t steps = 0;
};

/// Runs one trial to its end (or failure, or abort). Deterministic in (trial, study settings).
/// The sink may be null (nothing recorded).
TrialRun RunTrial(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink);

}  // namespace homeo::engine
