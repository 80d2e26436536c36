#include "homeo/engine/run.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <tbb/concurrent_queue.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/engine/spec.h"
#include "homeo/engine/trial.h"
#include "homeo/robots/physics.h"
#include "output.h"
#include "writer.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

std::atomic<int> g_signals{0};

extern "C" void OnSignal(int) {
  if (g_signals.fetch_add(1) >= 1) _exit(kExitInterrupted);  // second signal: leave at once
}

/// Installs the SIGINT/SIGTERM handlers of a run for its lifetime; restores the previous ones.
class SignalScope {
 public:
  SignalScope() {
    g_signals = 0;
    struct sigaction sa{};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  struct sigaction old_int_{}, old_term_{};
};

/// Exclusive lock on <dir>/.lock holding our PID; refuses if another process has it.
class DirLock {
 public:
  explicit DirLock(const fs::path& dir) {
    const std::string path = (dir / ".lock").string();
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw data::StorageError("cannot open " + path + ": " + std::strerror(errno));
    if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {0};
      const ssize_t n = pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      fd_ = -1;
      std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "unknown";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      busy_pid_ = pid;
      return;
    }
    const std::string me = std::to_string(getpid()) + "\n";
    if (ftruncate(fd_, 0) != 0 || pwrite(fd_, me.data(), me.size(), 0) < 0) {
      // The lock holds regardless of the PID text.
    }
  }
  ~DirLock() {
    if (fd_ >= 0) {
      if (ftruncate(fd_, 0) != 0) {
      }
      ::close(fd_);
    }
  }
  bool held() const { return fd_ >= 0; }
  const std::string& busy_pid() const { return busy_pid_; }

 private:
  int fd_ = -1;
  std::string busy_pid_;
};


std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char buf[32];
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

void WriteFileAtomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw data::StorageError("cannot write " + tmp.string());
  }
  fs::rename(tmp, p);
}

std::vector<data::PlannedTrial> ToPlanned(const std::vector<Trial>& trials) {
  std::vector<data::PlannedTrial> out;
  out.reserve(trials.size());
  for (const auto& t : trials) {
    data::PlannedTrial p;
    p.key = t.key;
    p.seed = static_cast<std::int64_t>(t.seed);
    p.point = t.point;
    p.repetition = t.repetition;
    for (const auto& [path, v] : t.params) {
      data::DbValue dv;
      if (auto b = std::get_if<bool>(&v)) dv = std::int64_t{*b ? 1 : 0};
      else if (auto i = std::get_if<std::int64_t>(&v)) dv = *i;
      else if (auto d = std::get_if<double>(&v)) dv = *d;
      else dv = std::get<std::string>(v);
      p.parameters.emplace_back(path, std::move(dv));
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

int RunStudy(const RunOptions& opt) {
  // 1. Everything that can be wrong with the input is found before anything is created.
  Spec spec;
  std::vector<Trial> trials;
  try {
    spec = ParseSpecFile(opt.spec_path);
    trials = Expand(spec, opt.max_trials);
  } catch (const SpecError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
  const fs::path dir = opt.out_dir.empty() ? fs::path("runs") / spec.study.name : fs::path(opt.out_dir);
  if (fs::exists(dir) && !fs::is_directory(dir)) {
    std::cerr << "error: " << dir.string() << " exists and is not a directory\n";
    return kExitBadInput;
  }
  // A directory with anything but homeo's own files and no results.sqlite is someone else's. (A
  // first run killed before it created its database leaves only homeo files: that resumes.)
  if (fs::is_directory(dir) && !fs::exists(dir / "results.sqlite")) {
    static const std::set<std::string> ours = {"trajectories", ".lock", "study.toml", "study.toml.tmp",
                                               "results.sqlite-journal", "results.sqlite-wal", "results.sqlite-shm"};
    for (const auto& e : fs::directory_iterator(dir))
      if (!ours.count(e.path().filename().string())) {
        std::cerr << "error: " << dir.string() << " is not empty and is not a homeo run directory (no results.sqlite)\n";
        return kExitBadInput;
      }
  }

  try {
    fs::create_directories(dir / "trajectories");
    DirLock lock(dir);
    if (!lock.held()) {
      std::cerr << "error: " << dir.string() << " is in use by another homeo process (pid " << lock.busy_pid() << ")\n";
      return kExitBadInput;
    }
    WriteFileAtomic(dir / "study.toml", spec.text);
    auto db = data::ResultsDb::OpenWriter((dir / "results.sqlite").string());
    std::set<std::string> kinds;
    for (const auto& t : trials) kinds.insert(std::get<std::string>(t.params.at("robot.kind")));
    std::vector<std::string> metric_names;
    for (const auto& k : kinds)
      for (const auto& m : MetricNames(k)) metric_names.push_back(m);
    // What changed since the last plan registered in this directory.
    const std::vector<std::string> before = db.ActiveKeys();
    const auto before_hash = db.SpecHash(spec.study.name);
    db.RegisterPlan(spec.study.name, spec.study.seed, spec.hash, spec.text, ToPlanned(trials), metric_names);
    if (!before.empty() && before_hash != spec.hash && !opt.quiet) {
      std::set<std::string> now;
      for (const auto& t : trials) now.insert(t.key);
      std::int64_t unchanged = 0;
      for (const auto& k : before) unchanged += now.count(k) ? 1 : 0;
      std::cerr << "homeo: the spec changed since the last run in " << dir.string() << ": "
                << static_cast<std::int64_t>(now.size()) - unchanged << " trials added, "
                << static_cast<std::int64_t>(before.size()) - unchanged << " removed, " << unchanged
                << " unchanged (finished ones are kept)\n";
    }

    // 2. Resume: drop leftover temporary files; a done trial whose file is unreadable runs again.
    for (const auto& e : fs::directory_iterator(dir / "trajectories"))
      if (e.path().extension() == ".tmp") fs::remove(e.path());
    std::set<std::string> done;
    std::vector<std::string> broken;
    for (const auto& d : db.DoneTrials()) {
      const std::int64_t rows = (d.steps + spec.study.record_every - 1) / spec.study.record_every;
      if (!d.trajectory.empty() && !data::IsReadableTrajectory((dir / d.trajectory).string(), rows))
        broken.push_back(d.key);
      else
        done.insert(d.key);
    }
    if (!broken.empty()) {
      std::cerr << "note: " << broken.size() << " done trial(s) have a missing or unreadable trajectory file; running them again\n";
      db.MarkPending(broken, "trajectory file missing or unreadable");
    }
    std::set<std::string> failed_before;
    {
      auto t = db.Query("SELECT key FROM trials WHERE active = 1 AND status = 'failed'");
      for (const auto& r : t.rows) failed_before.insert(*r[0]);
    }
    std::vector<const Trial*> todo;
    for (const auto& t : trials) {
      if (done.count(t.key)) continue;
      if (failed_before.count(t.key) && !opt.retry_failed) continue;
      todo.push_back(&t);
    }
    const std::int64_t total = static_cast<std::int64_t>(trials.size());
    const std::int64_t already = total - static_cast<std::int64_t>(todo.size());
    const int threads =
        opt.threads > 0 ? opt.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    if (!opt.quiet) {
      std::cerr << "homeo: study \"" << spec.study.name << "\": " << total << " trials, " << already
                << " already finished, " << todo.size() << " to run on " << threads << " thread(s) -> "
                << dir.string() << "\n";
    }

    // 3. Run on the pool; the main thread shows progress and watches for signals.
    SignalScope signals;
    std::atomic<bool> stop_new{false}, abort_running{false};
    std::atomic<std::int64_t> sim_steps{0}, run_done{0}, run_failed{0};
    Writer writer(dir, &db);
    TrialOptions topt;
    topt.study = &spec.study;
    topt.abort = &abort_running;
    std::exception_ptr worker_error;
    std::mutex err_mu;
    std::atomic<bool> finished{false};
    // Worker threads are joined before we return (finalize): no TBB thread outlives the run.
    tbb::task_scheduler_handle tbb_handle{tbb::attach{}};
    std::thread pool([&] {
      try {
        tbb::task_arena arena(threads);
        arena.execute([&] {
          tbb::parallel_for(
              tbb::blocked_range<std::size_t>(0, todo.size(), 1),
              [&](const tbb::blocked_range<std::size_t>& r) {
                robots::PrepareThreadForPhysics();
                for (std::size_t i = r.begin(); i != r.end(); ++i) {
                  if (stop_new.load() || writer.failed()) return;
                  try {
                    TrialRun tr = RunTrial(*todo[i], topt, &writer);
                    sim_steps += tr.steps;
                    if (!tr.interrupted) (tr.record.failed ? run_failed : run_done).fetch_add(1);
                  } catch (const std::exception& e) {
                    // A failed trial is a value: record it, go on with the sweep.
                    data::TrialRecord rec;
                    rec.key = todo[i]->key;
                    rec.failed = true;
                    rec.error = std::string("internal error: ") + e.what();
                    writer.Finish(rec.key, data::TrajectoryChunk{}, std::move(rec));
                    run_failed.fetch_add(1);
                  }
                }
              },
              tbb::simple_partitioner());
        });
      } catch (...) {
        std::lock_guard<std::mutex> g(err_mu);
        worker_error = std::current_exception();
      }
      finished = true;
    });

    const bool tty = isatty(STDERR_FILENO) && !opt.quiet;
    const auto start = std::chrono::steady_clock::now();
    auto last_line = start;
    std::optional<std::chrono::steady_clock::time_point> first_signal;
    auto progress = [&](bool final) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const std::int64_t d = run_done + run_failed;
      const std::int64_t remaining = static_cast<std::int64_t>(todo.size()) - d;
      const double eta = d > 0 ? el / static_cast<double>(d) * static_cast<double>(remaining) : std::numeric_limits<double>::quiet_NaN();
      const double rate = el > 0 ? static_cast<double>(sim_steps.load()) * 0.01 / el : 0;
      char buf[256];
      std::snprintf(buf, sizeof buf, "%lld/%lld trials, %lld failed, ETA %s, %.0f sim-s/s",
                    static_cast<long long>(already + d), static_cast<long long>(total),
                    static_cast<long long>(run_failed.load()), FormatDuration(final ? 0 : eta).c_str(), rate);
      if (tty) {
        const int width = 30;
        const int filled = total > 0 ? static_cast<int>(width * (already + d) / total) : width;
        std::string bar(static_cast<std::size_t>(filled), '#');
        bar.resize(width, '-');
        std::cerr << "\r[" << bar << "] " << buf << "\033[K" << (final ? "\n" : "") << std::flush;
      } else if (!opt.quiet) {
        std::cerr << "progress: " << buf << "\n";
      }
    };
    while (!finished.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const auto now = std::chrono::steady_clock::now();
      if (g_signals.load() > 0 && !first_signal) {
        stop_new = true;
        first_signal = now;
        if (!opt.quiet)
          std::cerr << (tty ? "\n" : "") << "homeo: interrupted; finishing running trials (up to "
                    << opt.grace_seconds << " s), press Ctrl-C again to stop at once\n";
      }
      if (first_signal && std::chrono::duration<double>(now - *first_signal).count() > opt.grace_seconds)
        abort_running = true;
      if (writer.failed()) {  // nothing more can be stored: stop the running trials too
        stop_new = true;
        abort_running = true;
      }
      if (tty ? now - last_line > std::chrono::milliseconds(200) : now - last_line > std::chrono::seconds(5)) {
        progress(false);
        last_line = now;
      }
    }
    pool.join();
    tbb::finalize(tbb_handle, std::nothrow);
    writer.Stop();
    if (!opt.quiet) progress(true);
    if (worker_error) std::rethrow_exception(worker_error);
    if (writer.failed()) {
      std::cerr << "error: storage: " << writer.error() << "\n";
      return kExitError;
    }
    const bool interrupted = g_signals.load() > 0;
    const auto counts = db.Counts();
    if (!opt.quiet) {
      std::cerr << "homeo: " << counts.done << " done, " << counts.failed << " failed, " << counts.pending
                << " pending\n";
      if (counts.failed > 0) std::cerr << "homeo: see failures with: " << opt.program << " status " << dir.string() << "\n";
    }
    if (interrupted) {
      if (!opt.quiet) std::cerr << "homeo: resume with: " << opt.program << " resume " << dir.string() << "\n";
      return kExitInterrupted;
    }
    if (!opt.quiet) {
      std::cout << "results: " << (dir / "results.sqlite").string() << "\n"
                << "trajectories: " << (dir / "trajectories").string() << "/<key>.h5\n"
                << "example query:\n  " << opt.program << " query " << dir.string()
                << " \"SELECT \\\"robot.kind\\\", avg(pred_error), count(*) FROM results GROUP BY 1\"\n";
    }
    return counts.failed > 0 ? kExitTrialsFailed : kExitOk;
  } catch (const data::StorageError& e) {
    std::cerr << "error: storage: " << e.what() << "\n";
    return kExitError;
  } catch (const fs::filesystem_error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitError;
  }
}

bool CheckRunDirectory(const std::string& dir) {
  if (!fs::is_directory(dir)) {
    std::cerr << "error: " << dir << " is not a directory\n";
    return false;
  }
  if (!fs::exists(fs::path(dir) / "results.sqlite")) {
    std::cerr << "error: " << dir << " is not a homeo run directory (no results.sqlite)\n";
    return false;
  }
  return true;
}

int PrintStatus(const std::string& dir) {
  if (!CheckRunDirectory(dir)) return kExitBadInput;
  try {
    auto db = data::ResultsDb::OpenReader((fs::path(dir) / "results.sqlite").string());
    const auto c = db.Counts();
    std::cout << "study: " << db.StudyName().value_or("?") << "\n"
              << "trials: " << c.total() << "\n  done: " << c.done << "\n  failed: " << c.failed
              << "\n  pending: " << c.pending << "\n";
    const auto fails = db.LastFailures(10);
    if (!fails.empty()) {
      std::cout << "last failures:\n";
      for (const auto& f : fails)
        std::cout << "  " << f.key << " at step " << f.step << ": " << f.error << "\n";
    }
    return kExitOk;
  } catch (const data::StorageError& e) {
    std::cerr << "error: storage: " << e.what() << "\n";
    return kExitError;
  }
}

int PrintPlan(const std::string& spec_path, int rows, std::int64_t max_trials) {
  try {
    const Spec spec = ParseSpecFile(spec_path);
    const auto trials = Expand(spec, max_trials);
    int points = trials.empty() ? 0 : trials.back().point + 1;
    std::cout << "study \"" << spec.study.name << "\": " << trials.size() << " trials (" << points
              << " parameter points x " << spec.study.repetitions << " repetitions), "
              << spec.study.duration << " s simulated each\n";
    if (trials.empty()) return kExitOk;
    // Columns: key, repetition, seed, robot.kind, then every swept path; widths fit the rows shown.
    std::vector<std::string> header = {"key", "rep", "seed", "robot.kind"};
    for (const auto& p : trials.front().swept)
      if (p != "robot.kind") header.push_back(p);
    std::vector<std::vector<std::string>> table;
    for (int i = 0; i < rows && i < static_cast<int>(trials.size()); ++i) {
      const auto& t = trials[static_cast<std::size_t>(i)];
      std::vector<std::string> row = {t.key, std::to_string(t.repetition), std::to_string(t.seed),
                                      std::get<std::string>(t.params.at("robot.kind"))};
      for (std::size_t c = 4; c < header.size(); ++c) {
        auto it = t.params.find(header[c]);
        row.push_back(it == t.params.end() ? "-" : ValueText(it->second));
      }
      table.push_back(std::move(row));
    }
    std::vector<std::size_t> width(header.size());
    for (std::size_t c = 0; c < header.size(); ++c) {
      width[c] = header[c].size();
      for (const auto& r : table) width[c] = std::max(width[c], r[c].size());
    }
    auto print = [&](const std::vector<std::string>& r) {
      for (std::size_t c = 0; c < r.size(); ++c)
        std::cout << r[c] << (c + 1 < r.size() ? std::string(width[c] - r[c].size() + 2, ' ') : "\n");
    };
    print(header);
    for (const auto& r : table) print(r);
    if (static_cast<int>(trials.size()) > rows)
      std::cout << "... " << trials.size() - static_cast<std::size_t>(rows) << " more (--rows N shows more)\n";
    return kExitOk;
  } catch (const SpecError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
}

int RunQuery(const std::string& dir, const std::string& sql, const std::string& format) {
  if (!CheckRunDirectory(dir)) return kExitBadInput;
  if (!IsOutputFormat(format)) {
    std::cerr << "error: --format must be table, csv or json, not \"" << format << "\"\n";
    return kExitBadInput;
  }
  try {
    auto db = data::ResultsDb::OpenReader((fs::path(dir) / "results.sqlite").string());
    PrintTable(db.Query(sql), format, std::cout);
    return kExitOk;
  } catch (const data::QueryError& e) {
    std::cerr << "error: query: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const data::StorageError& e) {
    std::cerr << "error: storage: " << e.what() << "\n";
    return kExitError;
  }
}

}  // namespace homeo::engine
