#pragma once
// Exit codes of the homeo command, and the one mapping from an engine error to a code and the
// message the user sees.

#include <exception>
#include <string>

namespace homeo::cli {

enum ExitCode : int {
  kExitOk = 0,
  kExitError = 1,         ///< storage or internal error
  kExitBadInput = 2,      ///< bad spec, command line or run directory
  kExitTrialsFailed = 3,  ///< finished, some trials failed
  kExitInterrupted = 130,
};

/// The exit code for an error thrown by the engine: BadInput (specs, arguments, directories)
/// and data::QueryError (the user's SQL) are bad input; data::StorageError, filesystem errors
/// and anything else are errors.
int ExitCodeFor(const std::exception_ptr& error);

/// The line printed for an error: "error: " + the message, after a prefix by kind: none for bad
/// input (its message says what), `context` (e.g. "query: ") for SQL errors, "storage: " for
/// storage errors; with `context_for_other`, `context` for storage and any other error too.
std::string ErrorLine(const std::exception_ptr& error, const std::string& context = "", bool context_for_other = false);

}  // namespace homeo::cli
