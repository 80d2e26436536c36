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
  kExitClaimsFailed = 3,  ///< homeo check: some claim failed or lacks data (docs/claims.md)
  kExitDiffers = 3,       ///< homeo verify: a trial differs; homeo reproduction --check: the page does
  kExitInterrupted = 130,
};

/// The exit code for an error thrown by the engine: BadInput (specs, arguments, directories) is
/// bad input, and so is data::QueryError when the command ran the user's SQL (`user_sql`: query,
/// pareto, report); otherwise a query error is homeo's own SQL failing on a damaged database, a
/// storage error like data::StorageError, filesystem errors and anything else.
int ExitCodeFor(const std::exception_ptr& error, bool user_sql = false);

/// The line printed for an error: "error: " + the message, after a prefix by kind: none for bad
/// input (its message says what), `context` (e.g. "query: ") for the user's SQL errors, "storage: " for
/// storage errors; with `context_for_other`, `context` for storage and any other error too.
std::string ErrorLine(const std::exception_ptr& error, const std::string& context = "", bool context_for_other = false,
                      bool user_sql = false);

}  // namespace homeo::cli
