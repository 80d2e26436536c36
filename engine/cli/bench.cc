#include "bench.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <thread>

#include "homeo/core/build_info.h"
#include "homeo/core/rng.h"
#include "homeo/kinds/registry.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"
#include "homeo/robots/physics.h"
#include "homeo/run/rates.h"
#include "homeo/run/trial.h"
#include "homeo/run/writer.h"
#include "homeo/spec/spec.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Homeokinetic controller steps per second at m×n with the given model on a fixed table of
/// bounded inputs (the model learns from them as on a robot).
/// `direct` false runs the step on the Eigen reference kernel (the implementation up to homeo-model-4).
/// `model` "lwr-reference" is the LWR model's reference implementation (MakeLwrReferenceModel).
double ControllerRate(int n, int m, double seconds, const std::string& model = "linear", int units = 0,
                      bool direct = true) {
  learners::HomeokineticParams p;
  p.n = n;
  p.m = m;
  p.direct_kernel = direct;
  Rng model_rng(7);
  ParamSet params;
  if (units > 0) params["model.units"] = Value{std::int64_t{units}};
  learners::HomeokineticController c(p, model == "lwr-reference"
                                            ? learners::MakeLwrReferenceModel(learners::LwrModelParams{}, n, m)
                                            : FindModelKind(model)->bind(params)->MakeModel(n, m, model_rng));
  Rng rng(42);
  std::vector<Eigen::VectorXd> xs(1024, Eigen::VectorXd(n));
  for (auto& x : xs)
    for (int i = 0; i < n; ++i) x[i] = rng.Uniform(-0.8, 0.8);
  Eigen::VectorXd y(m);
  std::int64_t steps = 0;
  const auto t0 = Clock::now();
  double el = 0;
  do {
    for (int k = 0; k < 4096; ++k) c.Step(xs[static_cast<std::size_t>(steps++ & 1023)], y);
    el = Elapsed(t0);
  } while (el < seconds);
  if (!c.Finite()) std::cerr << "warning: controller diverged during the benchmark\n";
  return static_cast<double>(steps) / el;
}

/// Whole-trial control steps per second on `threads` threads, each running trials back to back.
/// With `record`, every step is recorded and written to HDF5 by the single writer (files go to a
/// temporary directory that is removed afterwards); the time includes the writer's last flush.
double TrialRate(const std::string& spec_text, int threads, double seconds, bool record) {
  const Spec spec = ParseSpecText(spec_text, "<bench>");
  const Trial trial = Expand(spec).front();
  std::atomic<std::int64_t> steps{0}, counter{0};
  const fs::path dir = fs::temp_directory_path() / ("homeo-bench-" + std::to_string(::getpid()));
  std::unique_ptr<Writer> writer;
  if (record) {
    fs::create_directories(dir);
    writer =
        std::make_unique<Writer>([dir](const std::string& key) { return (dir / (key + ".h5")).string(); }, nullptr);
  }
  const auto t0 = Clock::now();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(
        0, threads,
        [&](int) {
          robots::PrepareThreadForPhysics();
          TrialOptions o;
          o.study = &spec.study;
          o.record = record;
          Trial t = trial;
          do {  // at least one whole trial per thread
            t.key = trial.key + "-" + std::to_string(counter++);
            steps += RunTrial(t, o, writer.get()).steps;
          } while (Elapsed(t0) < seconds);
        },
        tbb::static_partitioner());
  });
  if (writer) {
    writer->Stop();
    if (writer->failed()) std::cerr << "warning: bench writer: " << writer->error() << "\n";
  }
  const double rate = static_cast<double>(steps.load()) / Elapsed(t0);
  if (record) fs::remove_all(dir);
  return rate;
}

/// Whole-trial rates without and with recording, measured in alternation: four rounds of
/// TrialRate without recording, then with it, each for half of `seconds`; each rate is the steps
/// of its rounds over their time. Drift of the machine's speed (on the development VM, ±10 % and
/// more over a minute) then falls on both alike.
struct Paired {
  double bare = 0, recorded = 0;
};
Paired PairedTrialRates(const std::string& spec_text, int threads, double seconds) {
  double steps[2] = {0, 0}, time[2] = {0, 0};
  for (int round = 0; round < 4; ++round)
    for (int rec = 0; rec < 2; ++rec) {
      const auto t0 = Clock::now();
      const double rate = TrialRate(spec_text, threads, seconds / 2, rec == 1);
      const double el = Elapsed(t0);
      steps[rec] += rate * el;
      time[rec] += el;
    }
  return {steps[0] / time[0], steps[1] / time[1]};
}

/// Bare physics: control periods per second of the trial's world with zero motor commands and
/// no controller, on `threads` threads, each stepping its own world.
double PhysicsRate(const std::string& spec_text, int threads, double seconds) {
  const Spec spec = ParseSpecText(spec_text, "<bench>");
  const Trial trial = Expand(spec).front();
  std::atomic<std::int64_t> steps{0};
  const auto t0 = Clock::now();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(
        0, threads,
        [&](int i) {
          robots::PrepareThreadForPhysics();
          Rng rng(static_cast<std::uint64_t>(i) + 1);
          auto world = trial.config.robot->MakeWorld(rng);
          Eigen::VectorXd x(world->SensorCount());
          const Eigen::VectorXd y = Eigen::VectorXd::Zero(world->MotorCount());
          std::int64_t n = 0;
          while (Elapsed(t0) < seconds) {
            for (int k = 0; k < 64; ++k) {
              world->Sense(x);
              world->Act(y);
            }
            n += 64;
          }
          steps += n;
        },
        tbb::static_partitioner());
  });
  return static_cast<double>(steps.load()) / Elapsed(t0);
}

/// A bench study of one robot kind (defaults), optionally with other sections appended.
std::string BenchSpec(const std::string& robot, const std::string& extra = "", double duration = 100.0) {
  return "[study]\nname = \"bench\"\nduration = " + std::to_string(duration) + "\n[robot]\nkind = \"" + robot + "\"\n" +
         extra;
}

}  // namespace

int RunBench(double seconds, const std::string& filter) {
  robots::PrepareThreadForPhysics();
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  std::printf("%-44s %14s %10s\n", "benchmark", "steps/s", "reference");
  auto row = [&](const std::string& name, auto fn, double reference) {
    if (!filter.empty() && name.find(filter) == std::string::npos) return;
    const double r = fn();
    if (reference > 0)
      std::printf("%-44s %14.0f %10.0f  (%.2fx)\n", name.c_str(), r, reference, r / reference);
    else
      std::printf("%-44s %14.0f %10s\n", name.c_str(), r, "-");
    std::fflush(stdout);
  };
  // Reference: LpzRobots' homeokinetic step on this machine kind (docs/robots.md).
  row(
      "homeokinetic step 1x1", [&] { return ControllerRate(1, 1, seconds); }, 0);
  row(
      "homeokinetic step 4x4", [&] { return ControllerRate(4, 4, seconds); }, 470000);
  row(
      "homeokinetic step 12x12", [&] { return ControllerRate(12, 12, seconds); }, 75000);
  // The same on the Eigen reference kernel, side by side (docs/performance.md "Controller step").
  row(
      "homeokinetic step 4x4, Eigen reference kernel",
      [&] { return ControllerRate(4, 4, seconds, "linear", 0, false); }, 470000);
  row(
      "homeokinetic step 12x12, Eigen reference kernel",
      [&] { return ControllerRate(12, 12, seconds, "linear", 0, false); }, 75000);
  for (const auto& model : ModelKinds()) {
    if (model->name == "linear") continue;
    const std::string mk = model->name;
    row(
        "homeokinetic step 4x4, model " + mk, [&] { return ControllerRate(4, 4, seconds, mk); }, 0);
    row(
        "homeokinetic step 12x12, model " + mk, [&] { return ControllerRate(12, 12, seconds, mk); }, 0);
  }
  // LWR's reference implementation (finite-difference curvature, docs/equations.md "LWR model"), side by side
  for (int k : {4, 12})
    row(
        "homeokinetic step " + std::to_string(k) + "x" + std::to_string(k) + ", model lwr reference",
        [&] { return ControllerRate(k, k, seconds, "lwr-reference"); }, 0);
  // How large can RTRL go at 100 Hz (thesis Sec 4.5.2: 15 units in real time)?
  for (int q : {15, 30, 60, 80, 100})
    row(
        "homeokinetic step 4x4, model rtrl q=" + std::to_string(q),
        [&] { return ControllerRate(4, 4, seconds, "rtrl", q); }, 0);
  const std::string all = std::to_string(cores) + " threads";
  // Reference: docs/robots.md, LpzRobots' trial with the homeokinetic controller, one core (0: none).
  const std::map<std::string, double> trial_reference = {{"rover", 69000}, {"sphere", 164000}, {"hexapod", 2100}};
  // Reference: a bare ODE four-wheel car on a heightfield with dWorldStep, one core.
  const std::map<std::string, double> physics_reference = {{"rover", 99000}};
  auto ref = [](const std::map<std::string, double>& m, const std::string& k) {
    auto it = m.find(k);
    return it == m.end() ? 0.0 : it->second;
  };
  // Every robot kind of the table: whole trials with and without recording, then the world alone.
  for (const auto& kind : RobotKinds()) {
    const std::string k = kind->name, spec = BenchSpec(k);
    const double tref = ref(trial_reference, k);
    // With and without recording, measured in alternation (PairedTrialRates), so that both rows
    // and recording's cost come from the same minutes of this noisy machine. The two rows of a
    // pair share one measurement; a --filter that selects only one of them still makes it.
    auto paired_rows = [&](const std::string& bare_name, const std::string& recorded_name, const std::string& text,
                           int threads, double secs, double reference) {
      std::optional<Paired> pair;
      auto paired = [&]() -> const Paired& {
        if (!pair) pair = PairedTrialRates(text, threads, secs);
        return *pair;
      };
      row(
          bare_name, [&] { return paired().bare; }, reference);
      row(
          recorded_name, [&] { return paired().recorded; }, reference);
      if (pair)
        std::printf("%-44s %13.1f%%\n", "  recording cost (alternating runs)",
                    100.0 * (1.0 - pair->recorded / pair->bare));
    };
    for (const int threads : {1, cores}) {
      const std::string on = threads == 1 ? std::string("1 thread") : all;
      paired_rows("trial " + k + ", " + on, "trial " + k + " + HDF5 every step, " + on, spec, threads, seconds,
                  threads == 1 ? tref : 0);
    }
    if (k == "sphere") {
      // The same at the length of a Ch. 4 trial (1200 s): the 100 s trials above carry a file's
      // creation and commit every 10,000 steps. Phases of at least 4 s, so that no thread idles
      // long at a phase's end waiting for the others' last trial.
      const std::string longer = BenchSpec(k, "", 1200.0);
      for (const int threads : {1, cores}) {
        const std::string on = threads == 1 ? std::string("1 thread") : all;
        paired_rows("trial sphere, 1200 s trials, " + on, "trial sphere + HDF5, 1200 s trials, " + on, longer, threads,
                    std::max(seconds, 8.0), 0);
      }
    }
    if (k == "rover" || k == "hexapod") {
      for (const auto& model : ModelKinds())
        if (model->name != "linear")
          row(
              "trial " + k + ", model " + model->name + ", 1 thread",
              [&] { return TrialRate(BenchSpec(k, "[model]\nkind = \"" + model->name + "\"\n"), 1, seconds, false); },
              0);
      for (const auto& ctrl : ControllerKinds())
        // Learning agents (actor-critic, ...) need a task and its robot: not a rover trial.
        if (ctrl->name != "homeokinetic" && !ctrl->episodic)
          row(
              "trial " + k + ", " + ctrl->name + " controller, 1 thread",
              [&] {
                return TrialRate(BenchSpec(k, "[controller]\nkind = \"" + ctrl->name + "\"\n"), 1, seconds, false);
              },
              0);
    }
    double bare = 0;
    if (k == "rover")  // the same car built from ODE calls alone, measured just before the rover
      row(
          "physics bare ODE car, 1 thread", [&] { return bare = robots::BareCarRate(seconds); },
          ref(physics_reference, k));
    double physics = 0;
    row(
        "physics " + k + ", 1 thread", [&] { return physics = PhysicsRate(spec, 1, seconds); },
        ref(physics_reference, k));
    if (bare > 0 && physics > 0)
      std::printf("%-44s %14.2fx\n", "  physics rover / bare ODE car, this run", physics / bare);
    if (k == "rover")  // the thesis's playground: 20 m, 36 boxes 1 m high (docs/robots.md#arena-and-terrain)
      row(
          "physics rover, boxes 20 m alpha 1, 1 thread",
          [&] {
            return PhysicsRate(
                BenchSpec(k, "terrain.kind = \"boxes\"\nterrain.difficulty = 1.0\nterrain.arena_size = 20.0\n"), 1,
                seconds);
          },
          0);
    row(
        "physics " + k + ", " + all, [&] { return PhysicsRate(spec, cores, seconds); }, 0);
  }
  std::printf(
      "(trial rows: control steps/s of whole trials, homeokinetic controller + linear model;\n"
      " physics rows: control periods/s of the world alone, zero motor commands, no controller;\n"
      " reference: docs/robots.md, this machine kind: LpzRobots' homeokinetic step alone, its rover (Sox),\n"
      " sphere and hexapod trials with the homeokinetic controller, one core, no logging, and a bare\n"
      " ODE four-wheel car on a heightfield; the \"physics bare ODE car\" row is that car measured here)\n");
  return 0;
}

namespace {

/// One thread's control steps per second of a trial of `robot` with `extra` spec text, recorded as
/// a study records (every record_every-th step to HDF5). The simulated duration grows until one
/// trial takes about a quarter of `seconds`, so slow kinds are measured on whole short trials and
/// fast ones are not dominated by their set-up; then trials run back to back for `seconds`.
double CalibrationRate(const std::string& robot, const std::string& extra, double seconds, int threads = 1) {
  double duration = 1.0;
  for (;;) {
    char d[32];
    std::snprintf(d, sizeof d, "%.2f", duration);
    const std::string spec =
        "[study]\nname = \"calibrate\"\nduration = " + std::string(d) + "\n[robot]\nkind = \"" + robot + "\"\n" + extra;
    const auto t0 = Clock::now();
    TrialRate(spec, 1, 0.0, true);
    const double el = Elapsed(t0);
    if (el >= seconds / 4 || duration >= 1e5) return TrialRate(spec, threads, seconds, true);
    duration *= std::min(64.0, std::max(2.0, seconds / 3 / std::max(el, 1e-4)));
  }
}

std::string HostName() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "";
  return buf;
}

}  // namespace

int RunCalibrate(double seconds, const std::string& path) {
  robots::PrepareThreadForPhysics();
  RateTable t;
  t.source = path;
  t.cores = static_cast<int>(std::thread::hardware_concurrency());
  t.host = HostName();
  t.homeo = std::string(Version()) + " (" + GitCommit() + ")";
  t.model_version = ModelVersion();
  {
    char buf[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    t.measured = buf;
  }
  std::printf("%-44s %14s\n", "rate (one trial, one thread, recorded)", "steps/s");
  auto measure = [&](const std::string& robot, const std::string& controller, const std::string& model,
                     const std::string& extra) {
    const std::string key = robot + "/" + controller + "/" + model;
    try {
      const double r = CalibrationRate(robot, extra, seconds);
      t.rates[key] = r;
      std::printf("%-44s %14.0f\n", key.c_str(), r);
    } catch (const std::exception& e) {  // a combination the kinds do not allow
      std::printf("%-44s %14s  (%s)\n", key.c_str(), "-", e.what());
    }
    std::fflush(stdout);
  };
  for (const auto& robot : RobotKinds()) {
    for (const auto& ctrl : ControllerKinds()) {
      if (ctrl->episodic) continue;  // learning runs need a task: their robot's homeokinetic rate stands in
      const std::string c = "[controller]\nkind = \"" + ctrl->name + "\"\n";
      if (!ctrl->has_model) {
        measure(robot->name, ctrl->name, "-", c);
        continue;
      }
      for (const auto& model : ModelKinds())
        measure(robot->name, ctrl->name, model->name, c + "[model]\nkind = \"" + model->name + "\"\n");
    }
  }
  if (t.cores > 1) {
    const double one = t.rates.count("rover/homeokinetic/linear") ? t.rates["rover/homeokinetic/linear"] : 0;
    const double all = CalibrationRate("rover", "", seconds, t.cores);
    if (one > 0) t.parallel_efficiency = std::clamp(all / (t.cores * one), 0.1, 1.0);
    std::printf("%-44s %14.2f  (%d threads: %.0f steps/s)\n", "parallel efficiency, rover", t.parallel_efficiency,
                t.cores, all);
  } else {
    t.parallel_efficiency = 1.0;
  }
  SaveRates(t, path);
  std::printf("stored in %s: homeo plan, run, and slurm estimate costs from it\n", path.c_str());
  return 0;
}

}  // namespace homeo::engine
