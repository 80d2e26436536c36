#include "homeo/report/gnuplot.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>

namespace fs = std::filesystem;

namespace homeo::engine {

/// A single-quoted gnuplot string (its only escape is '' for ').
std::string GnuplotQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'')
      o += "''";
    else if (c == '\n' || c == '\r')
      o += ' ';
    else
      o += c;
  }
  return o + "'";
}

/// Runs `program args...` in `cwd` (empty: here) and returns its exit code (127: not found,
/// 128: killed). Its stdout goes to `*out` (discarded if null), its stderr to `err` (discarded if
/// empty).
int RunProgram(const std::string& program, const std::vector<std::string>& args, const fs::path& cwd, std::string* out,
               const fs::path& err) {
  int fd[2] = {-1, -1};
  if (out && pipe(fd) != 0) return 126;
  std::vector<char*> argv{const_cast<char*>(program.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return 126;
  if (pid == 0) {
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    if (!std::freopen(err.empty() ? "/dev/null" : err.c_str(), "w", stderr)) _exit(126);
    if (out) {
      dup2(fd[1], STDOUT_FILENO);
      close(fd[0]);
      close(fd[1]);
    } else if (!std::freopen("/dev/null", "w", stdout)) {
      _exit(126);
    }
    execvp(program.c_str(), argv.data());
    _exit(127);
  }
  if (out) {
    close(fd[1]);
    char buf[4096];
    ssize_t n;
    while ((n = read(fd[0], buf, sizeof buf)) > 0) out->append(buf, static_cast<std::size_t>(n));
    close(fd[0]);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

/// Runs gnuplot on `script` in `dir`; returns "" or why it failed (with gnuplot's messages).
std::string RunGnuplot(const std::string& gnuplot, const fs::path& dir, const std::string& script) {
  const fs::path cwd = fs::absolute(dir), err = cwd / (script + ".log");
  const int code = RunProgram(gnuplot, {script}, cwd, nullptr, err);
  if (code == 127)
    return "gnuplot not found (\"" + gnuplot + "\"; Debian package gnuplot-nox, installed by scripts/setup)";
  if (code != 0) {
    std::ifstream in(err);
    return "gnuplot failed on " + script + ": " +
           std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  fs::remove(err);
  return "";
}

/// The first line `gnuplot --version` prints ("not found" if it does not run).
std::string GnuplotVersion(const std::string& gnuplot) {
  std::string s;
  if (RunProgram(gnuplot, {"--version"}, {}, &s, {}) != 0 || s.empty()) return "not found";
  return s.substr(0, s.find('\n'));
}

}  // namespace homeo::engine
