#pragma once
// The runner of a learning run (a trial whose controller is episodic): RunTrial hands such
// trials here (docs/rl.md "Tasks and episodes").

#include <cstdint>
#include <optional>
#include <string>

#include "homeo/run/trial.h"

namespace homeo::engine {

/// The common end of both runners: the control steps simulated and, after a failure, its reason
/// and step (`failed`, `error`, `error_step` of the record).
void SetOutcome(TrialRun& run, std::int64_t steps, const std::optional<std::string>& failure, std::int64_t fail_step);

/// Runs the episodes of a learning run; the same contract as RunTrial.
TrialRun RunLearningRun(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink);

}  // namespace homeo::engine
