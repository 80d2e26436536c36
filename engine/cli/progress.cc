#include "progress.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

namespace homeo::cli {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char buf[32];
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

void ProgressPrinter::Started(const engine::RunStart& s) {
  const auto& rc = s.reconciliation;
  if (rc.spec_changed && !quiet_)
    std::cerr << "homeo: the spec changed since the last run in " << s.dir.string() << ": " << rc.added
              << " trials added, " << rc.removed << " removed, " << rc.unchanged
              << " unchanged (finished ones are kept)\n";
  if (!rc.broken.empty())
    std::cerr << "note: " << rc.broken.size()
              << " done trial(s) have a missing or unreadable trajectory file; running them again\n";
  if (rc.kept_checkpoints > 0 && !quiet_)
    std::cerr << "homeo: " << rc.kept_checkpoints << " learning run(s) go on from their checkpoints\n";
  if (!quiet_)
    std::cerr << "homeo: study \"" << s.study << "\": " << s.total << " trials, " << s.already << " already finished, "
              << s.todo << " to run on " << s.threads << " thread(s) -> " << s.dir.string() << "\n";
  if (s.key_version != engine::kKeyVersion && !quiet_)
    std::cerr << "note: " << s.dir.string() << " holds trial keys of version " << s.key_version
              << " (every default in the key); its trials keep them. A new run directory gets version "
              << engine::kKeyVersion << " keys, which leave defaults out (docs/storage.md \"Trial keys\")\n";
  if (s.shard && !quiet_)
    std::cerr << "homeo: shard " << s.shard->Text() << ", split by " << engine::SplitRatesText(s.split) << "\n";
  last_ = std::chrono::steady_clock::now();
}

void ProgressPrinter::Line(const engine::RunProgress& p, bool final) {
  const std::int64_t d = p.done + p.failed;
  const std::int64_t remaining = p.todo - d;
  // the engine's estimate (rates.h); without one, from the trials ended so far
  const double eta = p.cost_total > 0 ? p.eta
                     : d > 0          ? p.elapsed / static_cast<double>(d) * static_cast<double>(remaining)
                                      : std::numeric_limits<double>::quiet_NaN();
  const double rate = p.elapsed > 0 ? p.sim_seconds / p.elapsed : 0;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%lld/%lld trials, %lld failed, ETA %s, %.0f sim-s/s",
                static_cast<long long>(p.already + d), static_cast<long long>(p.total),
                static_cast<long long>(p.failed), FormatDuration(final ? 0 : eta).c_str(), rate);
  if (tty_) {
    const int width = 30;
    const int filled = p.total > 0 ? static_cast<int>(width * (p.already + d) / p.total) : width;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(width, '-');
    std::cerr << "\r[" << bar << "] " << buf << "\033[K" << (final ? "\n" : "") << std::flush;
  } else if (!quiet_) {
    std::cerr << "progress: " << buf << "\n";
  }
}

void ProgressPrinter::Progress(const engine::RunProgress& p) {
  const auto now = std::chrono::steady_clock::now();
  if (tty_ ? now - last_ > std::chrono::milliseconds(200) : now - last_ > std::chrono::seconds(5)) {
    Line(p, false);
    last_ = now;
  }
}

void ProgressPrinter::Stopping(double grace_seconds) {
  if (!quiet_)
    std::cerr << (tty_ ? "\n" : "") << "homeo: interrupted; finishing running trials (up to " << grace_seconds
              << " s), press Ctrl-C again to stop at once\n";
}

void ProgressPrinter::Ended(const engine::RunProgress& p) {
  if (!quiet_) Line(p, true);
}

}  // namespace homeo::cli
