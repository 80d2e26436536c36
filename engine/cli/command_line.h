#pragma once
// What every sub-command of the homeo command line shares: option parsing (no abbreviations,
// --help, "missing argument" messages) and the one way an error leaves (exit_codes.h).

#include <boost/program_options.hpp>

#include <string>
#include <vector>

namespace homeo::cli {

/// Prints "error: ..." for a bad command line and returns the bad-input exit code.
int Usage(const std::string& error);

/// Parses a sub-command's options; returns false and sets `code` on --help or error.
bool Parse(const std::vector<std::string>& args, boost::program_options::options_description& desc,
           boost::program_options::positional_options_description& pos, boost::program_options::variables_map& vm,
           const char* usage, int& code);

/// Leaves with `code`. After a storage error HDF5 may hold a file it can no longer flush, and its
/// at-exit shutdown would retry (and was seen to crash); by then every store of ours is closed and
/// every uncommitted trajectory file deleted, so we leave without running at-exit handlers.
int Finish(int code);

/// Prints the current exception's error line and returns its exit code (leaving at once on an
/// error); `user_sql`: the command ran SQL the user wrote (query, pareto, report).
int Fail(const std::string& context = "", bool context_for_other = false, bool user_sql = false);

}  // namespace homeo::cli
