#pragma once
// The runner of a learning run (a trial whose controller is episodic): RunTrial hands such
// trials here (docs/rl.md "Tasks and episodes").

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "homeo/run/trial.h"

namespace homeo::engine {

/// The common end of both runners: the control steps simulated and, after a failure, its reason
/// and step (`failed`, `error`, `error_step` of the record).
void SetOutcome(TrialRun& run, std::int64_t steps, const std::optional<std::string>& failure, std::int64_t fail_step);

/// The name of the trajectory copy a checkpoint file's text names ("" for none), or nullopt when
/// the text is not a homeo checkpoint (docs/storage.md "Checkpoints").
std::optional<std::string> CheckpointCopyOf(const std::string& text);

/// The first line of the checkpoint file `path`: the copy it names ("" for none) and the episode
/// the run goes on with; nullopt when the file is not a homeo checkpoint.
struct CheckpointHeader {
  std::string copy;
  std::int64_t episode = 0;
};
std::optional<CheckpointHeader> ReadCheckpointHeader(const std::filesystem::path& path);

/// Runs the episodes of a learning run; the same contract as RunTrial. With a sink that keeps
/// checkpoints and TrialOptions::checkpoints set, it resumes from the trial's checkpoint there.
TrialRun RunLearningRun(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink);

}  // namespace homeo::engine
