#include "homeo/run/study.h"

#include "homeo/run/rates.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>

#include <unistd.h>

#include "homeo/data/storage_error.h"
#include "homeo/robots/physics.h"
#include "homeo/run/stage.h"
#include "homeo/run/trial.h"
#include "homeo/run/writer.h"
#include "learning_run.h"

namespace fs = std::filesystem;

namespace homeo::engine {

Plan PlanStudy(const std::string& spec_path, std::int64_t max_trials) {
  Plan p;
  p.spec = ParseSpecFile(spec_path);
  p.trials = Expand(p.spec, max_trials);
  return p;
}

namespace {

/// Runs `plan` in the run directory `where` (`start` arrives filled but for the counts).
RunSummary RunIn(const fs::path& where, const Plan& plan, const RunRequest& req, RunStart start, RunObserver& observer,
                 StopToken stop) {
  const Spec& spec = plan.spec;
  const std::vector<Trial>& trials = plan.trials;
  RunDir dir = RunDir::OpenForWriting(where, spec);

  // 2. Register the plan and bring the directory in line with it.
  start.reconciliation = dir.Reconcile(spec, trials, req.shard, start.split, plan.key_version);
  start.key_version = plan.key_version;
  const Reconciliation& rc = start.reconciliation;
  std::vector<const Trial*> todo;
  for (const auto& t : trials) {
    if (rc.done.count(t.key)) continue;
    if (rc.failed_before.count(t.key) && !req.retry_failed) continue;
    todo.push_back(&t);
  }
  start.study = spec.study.name;
  if (start.dir.empty()) start.dir = dir.path();
  start.total = static_cast<std::int64_t>(trials.size());
  start.todo = static_cast<std::int64_t>(todo.size());
  start.already = start.total - start.todo;
  start.threads = req.threads > 0 ? req.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  // Estimated cost of every trial to run, for the ETA (a malformed calibration is not worth failing over).
  RateTable rates;
  try {
    rates = LocalRates();
  } catch (const BadInput&) {
    rates = NominalRates();
  }
  std::vector<double> cost(todo.size());
  double cost_total = 0;
  for (std::size_t i = 0; i < todo.size(); ++i) cost_total += cost[i] = EstimatedSeconds(*todo[i], spec.study, rates);
  const double prior_speed = start.threads * (start.threads > 1 ? rates.parallel_efficiency : 1.0);
  observer.Started(start);

  // 3. Run on the pool; this thread reports progress and watches for stop requests.
  std::atomic<bool> stop_new{false}, abort_running{false};
  std::atomic<std::int64_t> sim_steps{0}, run_done{0}, run_failed{0};
  std::atomic<double> cost_done{0};
  Writer writer([&dir](const std::string& key) { return dir.Trajectory(key).string(); }, &dir.db(), dir.Checkpoints());
  TrialOptions topt;
  topt.study = &spec.study;
  topt.abort = &abort_running;
  topt.checkpoints = dir.Checkpoints();
  topt.checkpoint_every = req.checkpoint_every;
  topt.stop = &stop_new;  // a learning run checkpoints at its next episode boundary and stops
  std::exception_ptr worker_error;
  std::mutex err_mu;
  std::atomic<bool> finished{false};
  // Worker threads are joined before we return (finalize): no TBB thread outlives the run.
  tbb::task_scheduler_handle tbb_handle{tbb::attach{}};
  std::thread pool([&] {
    try {
      tbb::task_arena arena(start.threads);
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
                  if (!tr.interrupted) {
                    (tr.record.failed ? run_failed : run_done).fetch_add(1);
                    cost_done.fetch_add(cost[i]);
                  }
                } catch (const std::exception& e) {
                  // A failed trial is a value: record it, go on with the sweep.
                  data::TrialRecord rec;
                  rec.key = todo[i]->key;
                  rec.failed = true;
                  rec.error = std::string("internal error: ") + e.what();
                  writer.Finish(rec.key, data::TrajectoryChunk{}, std::move(rec));
                  run_failed.fetch_add(1);
                  cost_done.fetch_add(cost[i]);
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

  const auto t0 = std::chrono::steady_clock::now();
  auto progress = [&] {
    RunProgress p;
    p.total = start.total, p.already = start.already, p.todo = start.todo;
    p.done = run_done.load(), p.failed = run_failed.load();
    p.sim_seconds = static_cast<double>(sim_steps.load()) * robots::kControlPeriod;
    p.elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    p.cost_total = cost_total;
    p.cost_done = cost_done.load();
    const double left = std::max(0.0, p.cost_total - p.cost_done);
    // until every thread has ended a trial, the estimate alone; then the pace it is worked off at
    const bool observed = p.done + p.failed >= start.threads && p.cost_done > 0 && p.elapsed > 0;
    p.eta = observed ? left * p.elapsed / p.cost_done : left / prior_speed;
    return p;
  };
  std::optional<std::chrono::steady_clock::time_point> first_stop;
  while (!finished.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto now = std::chrono::steady_clock::now();
    if (stop.requested() && !first_stop) {
      stop_new = true;
      first_stop = now;
      observer.Stopping(req.grace_seconds);
    }
    if (first_stop && std::chrono::duration<double>(now - *first_stop).count() > req.grace_seconds)
      abort_running = true;
    if (writer.failed()) {  // nothing more can be stored: stop the running trials too
      stop_new = true;
      abort_running = true;
    }
    observer.Progress(progress());
  }
  pool.join();
  tbb::finalize(tbb_handle, std::nothrow);
  writer.Stop();
  observer.Ended(progress());
  if (worker_error) std::rethrow_exception(worker_error);
  if (writer.failed()) throw data::StorageError(writer.error());
  RunSummary s;
  s.dir = dir.path();
  s.progress = progress();
  s.interrupted = stop.requested();
  s.counts = dir.db().Counts();
  return s;
}

/// Forwards a staged run's events and publishes the stage every `every` seconds of progress.
class Publishing final : public RunObserver {
 public:
  Publishing(RunObserver& inner, const fs::path& stage, RunDir& out, double every)
      : inner_(inner), stage_(stage), out_(out), every_(every), last_(std::chrono::steady_clock::now()) {}
  void Started(const RunStart& s) override { inner_.Started(s); }
  void Progress(const RunProgress& p) override {
    inner_.Progress(p);
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_).count() < every_) return;
    last_ = now;
    PublishNow();
  }
  void Stopping(double grace) override {
    inner_.Stopping(grace);
    // At once: a task being cancelled may be killed before its grace time is over (Slurm's
    // KillWait, 30 s by default); what the running trials finish is published at the end.
    PublishNow();
  }
  void Ended(const RunProgress& p) override { inner_.Ended(p); }

 private:
  /// A publication that fails is reported and tried again at the next one, and at the end.
  void PublishNow() {
    try {
      Publish(stage_, out_);
      inner_.Published(true, "");
    } catch (const std::exception& e) {
      inner_.Published(false, e.what());
    }
  }
  RunObserver& inner_;
  const fs::path& stage_;
  RunDir& out_;
  double every_;
  std::chrono::steady_clock::time_point last_;
};

/// The table a shard is split by: --rates FILE, else the one its directory recorded (a resume
/// keeps its split), else the nominal rates. A --rates table the directory did not record is
/// refused (RunDir::CheckSplit).
SplitRates SplitRatesFor(const RunRequest& req, const fs::path& out) {
  std::optional<RunDir> there;
  try {
    there.emplace(RunDir::OpenReadOnly(out));
  } catch (const RunDirError&) {}  // not a run directory yet: a new shard
  if (req.rates_file.empty())
    return there ? there->RecordedSplitRates(*req.shard).value_or(SplitRates{}) : SplitRates{};
  SplitRates split = LoadSplitRates(req.rates_file);
  // Another table than the directory's is refused here, before anything is written to it or a
  // scratch stage is made and published back (RunIn would refuse it too, later).
  if (there) there->CheckSplit(*req.shard, split);
  return split;
}

}  // namespace

RunSummary RunStudy(const RunRequest& req, RunObserver& observer, StopToken stop) {
  // 1. Everything that can be wrong with the input is found before anything is created.
  Plan plan = PlanStudy(req.spec_path, req.max_trials);
  if (!req.rates_file.empty() && !req.shard)
    throw BadInput("--rates " + req.rates_file +
                   " sets the rates a shard split is dealt with: it goes with --shard I/N (a whole run's ETA "
                   "uses this machine's calibration)");
  const fs::path out = req.out_dir.empty() ? RunDir::DefaultFor(plan.spec) : fs::path(req.out_dir);
  // A directory made with version-1 keys keeps them: its trials resume as they were keyed and seeded.
  const int keys = RunDir::KeyVersionAt(out);
  if (keys != plan.key_version) {
    plan.trials = Expand(plan.spec, req.max_trials, keys);
    plan.key_version = keys;
  }
  RunStart start;
  start.shard = req.shard;
  if (req.shard) {
    start.split = SplitRatesFor(req, out);
    KeepShard(plan.trials, plan.spec.study, *req.shard, start.split.table);
  }
  const fs::path scratch = ResolveScratch(req.scratch, out);
  if (scratch.empty()) return RunIn(out, plan, req, start, observer, stop);

  // In scratch: the live directory is the stage; `out` receives whole files only.
  RunDir target = RunDir::OpenAsTarget(out);
  std::string name = "homeo-" + plan.spec.study.name;
  if (req.shard) name += "-shard-" + std::to_string(req.shard->index) + "-of-" + std::to_string(req.shard->count);
  const fs::path stage = scratch / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(stage);
  SeedStage(target, stage);
  start.dir = target.path();
  start.stage = stage;
  Publishing publishing(observer, stage, target, req.publish_every);
  RunSummary s;
  try {
    s = RunIn(stage, plan, req, start, publishing, stop);
  } catch (...) {
    try {
      Publish(stage, target);  // what was committed before the error
    } catch (...) {}
    throw;
  }
  try {
    Publish(stage, target);
  } catch (const std::exception& e) {
    throw data::StorageError(std::string(e.what()) + "; the run's results stay in " + stage.string() +
                             " (copy them to " + target.path().string() + " by hand, or resume from there)");
  }
  observer.Published(true, "");
  fs::remove_all(stage);
  s.dir = target.path();
  return s;
}

StatusReport ReadStatus(const fs::path& path, int failures) {
  RunDir dir = RunDir::OpenReadOnly(path);
  StatusReport r;
  r.counts = dir.db().Counts();
  r.study = dir.db().StudyName().value_or("?");
  r.last_failures = dir.db().LastFailures(failures);
  std::error_code ec;
  if (fs::is_directory(dir.Checkpoints(), ec))
    for (const auto& e : fs::directory_iterator(dir.Checkpoints(), ec)) {
      if (e.path().extension() != kCheckpointSuffix) continue;
      if (const auto header = ReadCheckpointHeader(e.path()))
        r.checkpoints.emplace_back(e.path().stem().string(), header->episode);
    }
  std::sort(r.checkpoints.begin(), r.checkpoints.end());
  return r;
}

data::ResultsDb::Table QueryRun(const fs::path& path, const std::string& sql) {
  RunDir dir = RunDir::OpenReadOnly(path);
  return dir.db().Query(sql);
}

}  // namespace homeo::engine
