#include "homeo/engine/bench.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <thread>

#include "homeo/core/rng.h"
#include "homeo/engine/spec.h"
#include "homeo/engine/trial.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"
#include "homeo/robots/physics.h"
#include "writer.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Homeokinetic controller steps per second at m×n with the given model on a fixed table of
/// bounded inputs (the model learns from them as on a robot).
double ControllerRate(int n, int m, double seconds, const std::string& model = "linear", int units = 0) {
  learners::HomeokineticParams p;
  p.n = n;
  p.m = m;
  Rng model_rng(7);
  std::unique_ptr<learners::ForwardModel> fm;
  if (model == "linear") fm = learners::MakeLinearModel(p.Linear(), n, m);
  if (model == "rls") fm = learners::MakeRlsModel({}, n, m);
  if (model == "lwr") fm = learners::MakeLwrModel({}, n, m);
  if (model == "esn") fm = learners::MakeEsnModel({}, n, m, model_rng);
  if (model == "rtrl") {
    learners::RtrlModelParams rp;
    if (units > 0) rp.units = units;
    fm = learners::MakeRtrlModel(rp, n, m, model_rng);
  }
  learners::HomeokineticController c(p, std::move(fm));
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
    fs::create_directories(dir / "trajectories");
    writer = std::make_unique<Writer>(dir, nullptr);
  }
  const auto t0 = Clock::now();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(0, threads, [&](int) {
      robots::PrepareThreadForPhysics();
      TrialOptions o;
      o.study = &spec.study;
      o.record = record;
      Trial t = trial;
      while (Elapsed(t0) < seconds) {
        t.key = trial.key + "-" + std::to_string(counter++);
        steps += RunTrial(t, o, writer.get()).steps;
      }
    }, tbb::static_partitioner());
  });
  if (writer) {
    writer->Stop();
    if (writer->failed()) std::cerr << "warning: bench writer: " << writer->error() << "\n";
  }
  const double rate = static_cast<double>(steps.load()) / Elapsed(t0);
  if (record) fs::remove_all(dir);
  return rate;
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
    tbb::parallel_for(0, threads, [&](int i) {
      robots::PrepareThreadForPhysics();
      Rng rng(static_cast<std::uint64_t>(i) + 1);
      auto world = MakeWorld(trial.params, rng);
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
    }, tbb::static_partitioner());
  });
  return static_cast<double>(steps.load()) / Elapsed(t0);
}

const char* kHexapod = R"(
[study]
name = "bench"
duration = 100.0
[robot]
kind = "hexapod"
)";

const char* kPendulum = R"(
[study]
name = "bench"
duration = 100.0
[robot]
kind = "pendulum"
)";

const char* kRover = R"(
[study]
name = "bench"
duration = 100.0
[robot]
kind = "rover"
)";

const char* kSphere = R"(
[study]
name = "bench"
duration = 100.0
[robot]
kind = "sphere"
)";

const char* kToy = R"(
[study]
name = "bench"
duration = 100.0
[robot]
kind = "toy1d"
)";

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
  // Reference: LpzRobots' homeokinetic step on this machine kind (ROBOTS.md).
  row("homeokinetic step 1x1", [&] { return ControllerRate(1, 1, seconds); }, 0);
  row("homeokinetic step 4x4", [&] { return ControllerRate(4, 4, seconds); }, 470000);
  row("homeokinetic step 12x12", [&] { return ControllerRate(12, 12, seconds); }, 75000);
  for (const char* model : {"rls", "lwr", "esn", "rtrl"}) {
    row(std::string("homeokinetic step 4x4, model ") + model, [&] { return ControllerRate(4, 4, seconds, model); }, 0);
    row(std::string("homeokinetic step 12x12, model ") + model, [&] { return ControllerRate(12, 12, seconds, model); }, 0);
  }
  // How large can RTRL go at 100 Hz (thesis Sec 4.5.2: 15 units in real time)?
  for (int q : {15, 30, 60, 80, 100})
    row("homeokinetic step 4x4, model rtrl q=" + std::to_string(q),
        [&] { return ControllerRate(4, 4, seconds, "rtrl", q); }, 0);
  const std::string all = std::to_string(cores) + " threads";
  row("trial toy1d, 1 thread", [&] { return TrialRate(kToy, 1, seconds, false); }, 0);
  row("trial toy1d + HDF5 every step, 1 thread", [&] { return TrialRate(kToy, 1, seconds, true); }, 0);
  row("trial pendulum, 1 thread", [&] { return TrialRate(kPendulum, 1, seconds, false); }, 0);
  row("trial pendulum + HDF5 every step, 1 thread", [&] { return TrialRate(kPendulum, 1, seconds, true); }, 0);
  row("trial pendulum, " + all, [&] { return TrialRate(kPendulum, cores, seconds, false); }, 0);
  row("trial pendulum + HDF5 every step, " + all, [&] { return TrialRate(kPendulum, cores, seconds, true); }, 0);
  row("physics pendulum, 1 thread", [&] { return PhysicsRate(kPendulum, 1, seconds); }, 0);
  row("physics pendulum, " + all, [&] { return PhysicsRate(kPendulum, cores, seconds); }, 0);
  // Reference: LpzRobots' rover + homeokinetic controller, one core (ROBOTS.md).
  row("trial rover, 1 thread", [&] { return TrialRate(kRover, 1, seconds, false); }, 69000);
  row("trial rover + HDF5 every step, 1 thread", [&] { return TrialRate(kRover, 1, seconds, true); }, 69000);
  row("trial rover, " + all, [&] { return TrialRate(kRover, cores, seconds, false); }, 0);
  for (const char* model : {"rls", "lwr", "esn", "rtrl"})
    row(std::string("trial rover, model ") + model + ", 1 thread",
        [&] { return TrialRate(std::string(kRover) + "[model]\nkind = \"" + model + "\"\n", 1, seconds, false); }, 0);
  row("trial rover, noise controller, 1 thread",
      [&] { return TrialRate(std::string(kRover) + "[controller]\nkind = \"noise\"\n", 1, seconds, false); }, 0);
  row("trial rover + HDF5 every step, " + all, [&] { return TrialRate(kRover, cores, seconds, true); }, 0);
  // Reference: a bare ODE four-wheel car on a heightfield with dWorldStep, one core (ROBOTS.md).
  row("physics rover, 1 thread", [&] { return PhysicsRate(kRover, 1, seconds); }, 99000);
  row("physics rover, " + all, [&] { return PhysicsRate(kRover, cores, seconds); }, 0);
  row("trial sphere, 1 thread", [&] { return TrialRate(kSphere, 1, seconds, false); }, 164000);
  row("trial sphere + HDF5 every step, 1 thread", [&] { return TrialRate(kSphere, 1, seconds, true); }, 164000);
  row("trial sphere, " + all, [&] { return TrialRate(kSphere, cores, seconds, false); }, 0);
  row("trial sphere + HDF5 every step, " + all, [&] { return TrialRate(kSphere, cores, seconds, true); }, 0);
  row("physics sphere, 1 thread", [&] { return PhysicsRate(kSphere, 1, seconds); }, 0);
  row("physics sphere, " + all, [&] { return PhysicsRate(kSphere, cores, seconds); }, 0);
  // Reference: LpzRobots' hexapod + homeokinetic controller, control every 2nd physics step.
  row("trial hexapod, 1 thread", [&] { return TrialRate(kHexapod, 1, seconds, false); }, 2100);
  row("trial hexapod + HDF5 every step, 1 thread", [&] { return TrialRate(kHexapod, 1, seconds, true); }, 2100);
  row("trial hexapod, " + all, [&] { return TrialRate(kHexapod, cores, seconds, false); }, 0);
  row("trial hexapod + HDF5 every step, " + all, [&] { return TrialRate(kHexapod, cores, seconds, true); }, 0);
  for (const char* model : {"rls", "lwr", "esn", "rtrl"})
    row(std::string("trial hexapod, model ") + model + ", 1 thread",
        [&] { return TrialRate(std::string(kHexapod) + "[model]\nkind = \"" + model + "\"\n", 1, seconds, false); }, 0);
  row("physics hexapod (2 ODE steps each), 1 thread", [&] { return PhysicsRate(kHexapod, 1, seconds); }, 0);
  row("physics hexapod (2 ODE steps each), " + all, [&] { return PhysicsRate(kHexapod, cores, seconds); }, 0);
  std::printf("(trial rows: control steps/s of whole trials, homeokinetic controller + linear model;\n"
              " physics rows: control periods/s of the world alone, zero motor commands, no controller;\n"
              " reference: ROBOTS.md, this machine kind: LpzRobots' homeokinetic step alone, its rover (Sox),\n"
              " sphere and hexapod trials with the homeokinetic controller, one core, no logging, and a bare\n"
              " ODE four-wheel car on a heightfield)\n");
  return 0;
}

}  // namespace homeo::engine
