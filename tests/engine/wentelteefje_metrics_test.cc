// The wentelteefje's metrics (docs/schema.md): curl_ups counts whole turns of the recorded roll,
// com_speed is the mean horizontal speed of the centre of mass; and a short trial through the
// engine records them.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "homeo/kinds/registry.h"
#include "homeo/robots/physics.h"
#include "homeo/run/trial.h"
#include "homeo/spec/spec.h"

using namespace homeo;
using namespace homeo::engine;

namespace {

// The value of `name` after feeding the wentelteefje kind's metric group the states `states`
// (laid out as the world's StateGroups).
double Fed(const std::string& name, const std::vector<Eigen::VectorXd>& states) {
  const auto kind = FindRobotKind("wentelteefje");
  const auto cfg = kind->bind(ParamSet{});
  Rng rng(1);
  robots::PrepareThreadForPhysics();
  const auto world = cfg->MakeWorld(rng);
  const StateLayout layout(world->StateGroups());
  for (const auto& def : cfg->Metrics())
    for (std::size_t i = 0; i < def.names.size(); ++i)
      if (def.names[i] == name) {
        auto group = def.make(layout);
        const Eigen::VectorXd x = Eigen::VectorXd::Zero(18);
        for (const auto& s : states) group->Add(x, s);
        std::vector<double> out;
        group->Values(out);
        return out.at(i);
      }
  ADD_FAILURE() << "no metric " << name;
  return 0;
}

Eigen::VectorXd State(double turns, double vx, double vy) {
  Eigen::VectorXd s = Eigen::VectorXd::Zero(15);
  s[3] = 1;  // qw
  s[10] = vx;
  s[11] = vy;
  s[13] = std::hypot(vx, vy);
  s[14] = turns;
  return s;
}

}  // namespace

TEST(WentelteefjeMetrics, CurlUpsCountsWholeTurnsOfTheRoll) {
  std::vector<Eigen::VectorXd> rolling, rocking, back;
  for (int t = 0; t <= 1000; ++t) {
    rolling.push_back(State(2.7 * t / 1000.0, 0, 0));                      // 2.7 turns forwards
    rocking.push_back(State(0.45 * std::sin(0.05 * t), 0, 0));             // ±0.45 turns: rocking, a flip
    back.push_back(State(t < 500 ? -1.2 * t / 500.0 : -1.2 + 0.5, 0, 0));  // 1.2 turns backwards
  }
  EXPECT_EQ(Fed("curl_ups", rolling), 2.0);
  EXPECT_EQ(Fed("curl_ups", rocking), 0.0);
  EXPECT_EQ(Fed("curl_ups", back), 1.0);
  EXPECT_EQ(Fed("curl_ups", {}), 0.0);
}

TEST(WentelteefjeMetrics, ComSpeedIsTheMeanHorizontalSpeed) {
  std::vector<Eigen::VectorXd> s;
  for (int t = 0; t < 100; ++t) s.push_back(State(0, t % 2 ? 0.3 : 0.0, t % 2 ? 0.4 : 0.2));
  EXPECT_NEAR(Fed("com_speed", s), (0.5 + 0.2) / 2, 1e-12);
}

// A short homeokinetic trial through the engine: hung for 5 s, then released; it neither fails nor
// leaves the metrics empty.
TEST(WentelteefjeMetrics, AHomeokineticTrialRunsAndHasItsMetrics) {
  const Spec spec = ParseSpecText(R"([study]
name = "went"
seed = 4
duration = 20.0
warmup = 6.0
[robot]
kind = "wentelteefje"
hang = true
hang_time = 5.0
)",
                                  "went.toml");
  const auto trials = Expand(spec);
  ASSERT_EQ(trials.size(), 1u);
  TrialOptions o;
  o.study = &spec.study;
  o.record = false;
  const TrialRun r = RunTrial(trials[0], o, nullptr);
  ASSERT_FALSE(r.record.failed) << r.record.error;
  std::vector<std::string> names;
  for (const auto& [n, v] : r.record.metrics) {
    names.push_back(n);
    if (n == "com_speed" || n == "curl_ups") {
      EXPECT_TRUE(std::isfinite(v)) << n;
    }
  }
  EXPECT_NE(std::find(names.begin(), names.end(), "com_speed"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "curl_ups"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "coverage"), names.end());
}
