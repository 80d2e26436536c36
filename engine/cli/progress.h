#pragma once
// What `homeo run` and `homeo resume` tell the user while a study runs: the plan against the
// directory, a progress bar on a terminal (a plain line every 5 s otherwise), the stop notice.

#include <chrono>
#include <string>

#include "homeo/run/study.h"

namespace homeo::cli {

class ProgressPrinter final : public engine::RunObserver {
 public:
  ProgressPrinter(bool quiet, bool tty) : quiet_(quiet), tty_(tty && !quiet) {}
  void Started(const engine::RunStart& s) override;
  void Progress(const engine::RunProgress& p) override;
  void Stopping(double grace_seconds) override;
  void Ended(const engine::RunProgress& p) override;

 private:
  void Line(const engine::RunProgress& p, bool final);
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point last_{};
};

/// "1h05m", "3m07s", "42s"; "--" when unknown.
std::string FormatDuration(double seconds);

}  // namespace homeo::cli
