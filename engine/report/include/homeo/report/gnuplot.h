#pragma once
// Running gnuplot (and other programs) without a shell.

#include <filesystem>
#include <string>
#include <vector>

namespace homeo::engine {

/// Runs `program args...` in `cwd` (empty: here) and returns its exit code (127: not found,
/// 128: killed). Its stdout goes to `*out` (discarded if null), its stderr to `err` (discarded if
/// empty).
int RunProgram(const std::string& program, const std::vector<std::string>& args, const std::filesystem::path& cwd,
               std::string* out, const std::filesystem::path& err);

/// Runs gnuplot on `script` in `dir`; returns "" or why it failed (with gnuplot's messages).
/// "gnuplot not found ..." when it cannot run at all.
std::string RunGnuplot(const std::string& gnuplot, const std::filesystem::path& dir, const std::string& script);

/// The first line `gnuplot --version` prints ("not found" if it does not run).
std::string GnuplotVersion(const std::string& gnuplot);

/// A single-quoted gnuplot string (its only escape is '' for '; newlines become spaces).
std::string GnuplotQuote(const std::string& s);

}  // namespace homeo::engine
