// Behaviour of the homeokinetic controller in the quick-start worlds, run through the engine's
// trial runner (thesis Sec 3.2.4 and 3.2.5.1).

#include <gtest/gtest.h>

#include <iostream>

#include "homeo/spec/spec.h"
#include "homeo/run/trial.h"

using namespace homeo::engine;

namespace {
double Metric(const TrialRun& r, const std::string& name) {
  for (const auto& [n, v] : r.record.metrics)
    if (n == name) return v;
  ADD_FAILURE() << "no metric " << name;
  return 0;
}
}  // namespace

// Thesis Figs 3.4-3.6: from rest, with eps_c = eps_a = 0.1, the pendulum escapes the resting
// position, swings up and makes full turns within 30 simulated minutes — for every seed tried.
TEST(Pendulum, EscapesRestAndMakesFullTurnsWithin30Minutes) {
  const Spec spec = ParseSpecText(R"([study]
name = "swing"
seed = 11
repetitions = 8
duration = 1800.0
[robot]
kind = "pendulum"
[controller]
eps_c = 0.1
[model]
eps_a = 0.1
)",
                                  "swing.toml");
  const auto trials = Expand(spec);
  ASSERT_EQ(trials.size(), 8u);
  TrialOptions o;
  o.study = &spec.study;
  o.record = false;
  for (const auto& t : trials) {
    const TrialRun r = RunTrial(t, o, nullptr);
    ASSERT_FALSE(r.record.failed) << r.record.error;
    const double turns = Metric(r, "full_turns"), cov = Metric(r, "state_coverage");
    std::cout << "seed " << t.seed << ": full_turns " << turns << ", state_coverage " << cov << "\n";
    EXPECT_GE(turns, 1.0) << "seed " << t.seed;
    EXPECT_GT(cov, 0.5) << "seed " << t.seed;  // swings through most of the (θ, ω) grid
  }
}

// With learning switched off the pendulum is driven only by its fixed controller: no turns.
TEST(Pendulum, FrozenControllerStaysNearRest) {
  const Spec spec = ParseSpecText(R"([study]
name = "frozen"
duration = 600.0
[robot]
kind = "pendulum"
[controller]
eps_c = 0.0
c_init = 0.0
)",
                                  "frozen.toml");
  TrialOptions o;
  o.study = &spec.study;
  o.record = false;
  const TrialRun r = RunTrial(Expand(spec).front(), o, nullptr);
  EXPECT_EQ(Metric(r, "full_turns"), 0.0);
  EXPECT_LT(Metric(r, "state_coverage"), 0.05);
}

// Thesis Sec 3.2.4 through the engine: x keeps jumping between the two branches.
TEST(Toy1d, XChangesSignAgainAndAgain) {
  const Spec spec = ParseSpecText(R"([study]
name = "toy"
duration = 1000.0
warmup = 500.0
[robot]
kind = "toy1d"
[controller]
eps_c = 1.0
)",
                                  "toy.toml");
  TrialOptions o;
  o.study = &spec.study;
  o.record = false;
  const TrialRun r = RunTrial(Expand(spec).front(), o, nullptr);
  EXPECT_GE(Metric(r, "sign_changes"), 20.0);
}
