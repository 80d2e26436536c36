// Internal models and baseline controllers end to end (issue 5, tests 7 and 8): curiosity on the
// sphere with its learning gain recorded; rover trials with every model at α = 0.5.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "util.h"

using namespace homeo_test;

namespace {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
}  // namespace

// Curiosity on the sphere (thesis Sec 3.3.2): linear and ESN models, with and without the
// exploratory factor, 10 simulated minutes each: every trial completes and /controller/learning_gain
// holds one finite value per recorded row that is not constant.
TEST(Curiosity, RunsTenMinutesOnTheSphereAndRecordsItsLearningGain) {
  const fs::path d = TempDir("curiosity");
  Write(d / "s.toml", R"([study]
name = "curiosity"
seed = 6
duration = 600.0
warmup = 60.0
record_every = 10
[robot]
kind = "sphere"
[controller]
kind = "curiosity"
[sweep.grid]
"controller.explore" = [true, false]
"model.kind" = ["linear", "esn"]
)");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "out").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Count(d / "out" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 4);
  int files = 0;
  for (const auto& e : fs::directory_iterator(d / "out" / "trajectories")) {
    const auto ds = AllDatasets(e.path());
    ASSERT_TRUE(ds.count("controller/learning_gain")) << e.path();
    const auto& g = ds.at("controller/learning_gain");
    EXPECT_EQ(g.size(), 6000u);
    EXPECT_TRUE(std::all_of(g.begin(), g.end(), [](double v) { return std::isfinite(v); }));
    EXPECT_GT(*std::max_element(g.begin(), g.end()), *std::min_element(g.begin(), g.end()));
    EXPECT_EQ(ds.at("controller/mean_error").size(), 6000u);
    ++files;
  }
  EXPECT_EQ(files, 4);
}

// Every model (and the noise controller) drives the rover at α = 0.5 for 20 simulated minutes
// without failure. LWR (~100 s per trial here) is left out of the sanitizer builds.
TEST(Models, EveryModelDrivesTheRoverTwentyMinutesAtHalfDifficulty) {
  const fs::path d = TempDir("every-model");
  std::string spec = R"([study]
name = "every-model"
seed = 2
duration = 1200.0
warmup = 120.0
record_every = 100
[robot]
kind = "rover"
terrain.difficulty = 0.5
[[sweep.variants]]
set = { "model.kind" = "linear" }
[[sweep.variants]]
set = { "model.kind" = "rls" }
[[sweep.variants]]
set = { "model.kind" = "esn" }
[[sweep.variants]]
set = { "model.kind" = "rtrl" }
[[sweep.variants]]
set = { "controller.kind" = "noise", "controller.tau" = 100.0 }
)";
  if (!kSanitized) spec += "[[sweep.variants]]\nset = { \"model.kind\" = \"lwr\" }\n";
  Write(d / "s.toml", spec);
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "out").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto db = d / "out" / "results.sqlite";
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'done'"), kSanitized ? 5 : 6);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE steps = 120000"), kSanitized ? 5 : 6);
  // The noise controller has no model: its prediction error is NULL, every other one is a number.
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE pred_error IS NULL AND \"controller.kind\" = 'noise'"), 1);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE pred_error IS NOT NULL"), kSanitized ? 4 : 5);
}

// Every model and controller draws its random numbers from its own trial's stream: the same
// study on 1 and on 2 threads gives bit-identical metrics and trajectories.
TEST(Models, EveryLearnerIsBitIdenticalOnOneAndTwoThreads) {
  const fs::path d = TempDir("learners-threads");
  Write(d / "s.toml", R"([study]
name = "learners"
seed = 9
repetitions = 2
duration = 20.0
warmup = 2.0
snapshot_every = 100
[robot]
kind = "pendulum"
[[sweep.variants]]
set = { "model.kind" = "rls" }
[[sweep.variants]]
set = { "model.kind" = "lwr", "model.window" = 100 }
[[sweep.variants]]
set = { "model.kind" = "esn", "model.units" = 20 }
[[sweep.variants]]
set = { "model.kind" = "rtrl", "model.units" = 6 }
[[sweep.variants]]
set = { "controller.kind" = "curiosity", "model.kind" = "esn", "model.units" = 20 }
[[sweep.variants]]
set = { "controller.kind" = "noise" }
)");
  for (const char* t : {"1", "2"}) {
    const auto r = Homeo("run " + (d / "s.toml").string() + " --threads " + t + " --out " + (d / t).string() + " -q");
    ASSERT_EQ(r.code, 0) << r.output;
  }
  const std::string q =
      "SELECT t.key, t.status, m.name, m.value FROM trials t JOIN metrics m ON m.trial_key = t.key ORDER BY t.key, "
      "m.name";
  const Rows a = Sql(d / "1" / "results.sqlite", q), b = Sql(d / "2" / "results.sqlite", q);
  EXPECT_EQ(a.size(), 12u * (5u + 5u));  // 12 pendulum trials: the 5 metrics of every trial and the pendulum's 5
  EXPECT_EQ(a, b);
  int files = 0;
  for (const auto& e : fs::directory_iterator(d / "1" / "trajectories")) {
    const auto da = AllDatasets(e.path()), db = AllDatasets(d / "2" / "trajectories" / e.path().filename());
    ASSERT_EQ(da.size(), db.size()) << e.path();
    for (const auto& [name, values] : da) {
      ASSERT_EQ(values.size(), db.at(name).size()) << name;
      EXPECT_EQ(0, std::memcmp(values.data(), db.at(name).data(), values.size() * sizeof(double))) << name;
    }
    ++files;
  }
  EXPECT_EQ(files, 12);
}

// The thesis program's LWR (model.kind = "lwr", model.kernel = "sensor"; docs/equations.md "LWR model")
// drives the rover in a short homeokinetic trial, with forward pairs and with the program's same-step pairs
// and fixed S = 0.05·I: both complete every step with a finite prediction error, the two differ, and the
// kernel is a column of the results.
TEST(Models, SensorKernelLwrDrivesTheRover) {
  const fs::path d = TempDir("lwr-sensor");
  Write(d / "s.toml", R"([study]
name = "lwr-sensor"
seed = 4
duration = 30.0
warmup = 5.0
record_every = 100
[robot]
kind = "rover"
terrain.difficulty = 0.5
[model]
kind = "lwr"
kernel = "sensor"
[[sweep.variants]]
set = { "model.same_step_pairs" = false }
[[sweep.variants]]
set = { "model.same_step_pairs" = true, "model.s_fixed" = 0.05 }
)");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "out").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto db = d / "out" / "results.sqlite";
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'done'"), 2);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE steps = 3000 AND \"model.kernel\" = 'sensor'"), 2);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM results WHERE pred_error IS NOT NULL AND pred_error >= 0 AND "
                  "pred_error < 1e3"),
            2);
  EXPECT_EQ(Count(db, "SELECT count(DISTINCT pred_error) FROM results"), 2);
}
