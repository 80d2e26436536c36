// A robot kind added through the table of kinds alone: this file defines it (world, parameter
// visitor, config with factory and metrics), one line registers it, and a whole study runs with
// it in-process: spec parsing and validation, expansion, the run directory, recording, metrics.

#include <gtest/gtest.h>

#include <cmath>

#include "homeo/analysis/metrics.h"
#include "homeo/kinds/registry.h"
#include "homeo/run/study.h"
#include "homeo/spec/schema.h"
#include "util.h"

using namespace homeo;
using namespace homeo::engine;
using namespace homeo_test;

namespace {

// ---- the new kind: a damped spring driven by the motor, x = position -----------------------

struct SpringParams {
  double stiffness = 4.0;  ///< 1/s²
  double damping = 0.5;    ///< 1/s
  double gain = 2.0;       ///< acceleration per unit motor command
};

template <class V>
void VisitSpring(V& v, SpringParams& p) {
  v.Real("stiffness", p.stiffness, 0, 100, "1/s²", "spring constant per unit mass");
  v.Real("damping", p.damping, 0, 10, "1/s", "viscous damping per unit mass");
  v.Real("gain", p.gain, 0, 10, "m/s²", "acceleration at motor command 1");
}

class SpringWorld final : public robots::World {
 public:
  SpringWorld(const SpringParams& p, Rng& rng) : p_(p), rng_(rng) {}
  int SensorCount() const override { return 1; }
  int MotorCount() const override { return 1; }
  void Sense(Eigen::VectorXd& x) override { x[0] = pos_ + rng_.Uniform(-0.01, 0.01); }
  void Act(const Eigen::VectorXd& y) override {
    const double a = -p_.stiffness * pos_ - p_.damping * vel_ + p_.gain * y[0];
    vel_ += a * robots::kControlPeriod;
    pos_ += vel_ * robots::kControlPeriod;
  }
  std::vector<robots::StateGroup> StateGroups() const override {
    return {{"world/spring", {"velocity", "position"}, "m/s; m"}};
  }
  void State(Eigen::VectorXd& s) const override {
    s[0] = vel_;
    s[1] = pos_;
  }
  std::optional<robots::WorldFault> Check() const override {
    if (!std::isfinite(pos_) || std::abs(pos_) > 1e3) return robots::WorldFault{"spring diverged"};
    return std::nullopt;
  }

 private:
  SpringParams p_;
  Rng& rng_;
  double pos_ = 0, vel_ = 0;
};

/// Mean |position|, looked up by name in the world's state layout.
class Amplitude final : public MetricGroup {
 public:
  explicit Amplitude(const StateLayout& l) : column_(l.Column("world/spring", "position")) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override { mean_.Add(std::abs(s[column_])); }
  void Values(std::vector<double>& out) const override { out.push_back(mean_.Value()); }

 private:
  Eigen::Index column_;
  analysis::Mean mean_;
};

class Spring final : public RobotConfigOf<SpringParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<robots::World> MakeWorld(Rng& rng) const override {
    return std::make_unique<SpringWorld>(params, rng);
  }
  std::vector<MetricDef> Metrics() const override {
    return {{{"amplitude"}, [](const StateLayout& l) { return std::make_unique<Amplitude>(l); }}};
  }
};

RobotKind SpringKind() {
  return MakeKind<RobotKind, Spring>("robot", "spring", [](auto& v, auto& p) { VisitSpring(v, p); });
}

class Quiet final : public RunObserver {};

}  // namespace

TEST(Registry, ANewRobotKindRunsAStudyThroughTheRegistryAlone) {
  const KindRegistration registered = RegisterRobotKind(SpringKind());  // the one registry line

  // The spec schema and its documentation know the kind and its fields.
  EXPECT_NE(GetSchema()->Field("robot.stiffness", "spring"), nullptr);
  EXPECT_NE(SpecReferenceMarkdown().find("### robot.kind = \"spring\""), std::string::npos);
  EXPECT_EQ(MetricNames(*FindRobotKind("spring")),
            (std::vector<std::string>{"pred_error", "tle", "mean_abs_x", "mean_abs_y", "c_diag", "amplitude"}));

  // Its fields are validated like every other kind's.
  const fs::path dir = TempDir("registry_spring");
  Write(dir / "bad.toml", "[study]\nname = \"s\"\n[robot]\nkind = \"spring\"\nstiffness = -1.0\n");
  try {
    PlanStudy((dir / "bad.toml").string(), 100);
    ADD_FAILURE() << "a negative stiffness was accepted";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("robot.stiffness: expected a value in [0.0, 100.0], found float -1.0"),
              std::string::npos)
        << e.what();
  }

  Write(dir / "spring.toml",
        "[study]\nname = \"spring\"\nrepetitions = 2\nduration = 20.0\nwarmup = 2.0\n"
        "[robot]\nkind = \"spring\"\n[controller]\neps_c = 0.1\n"
        "[sweep.grid]\n\"robot.stiffness\" = [1.0, 9.0]\n");
  RunRequest req;
  req.spec_path = (dir / "spring.toml").string();
  req.out_dir = (dir / "run").string();
  req.threads = 2;
  Quiet quiet;
  const RunSummary s = RunStudy(req, quiet);
  EXPECT_EQ(s.counts.done, 4);
  EXPECT_EQ(s.counts.failed, 0);
  EXPECT_FALSE(s.interrupted);

  // Results: its metric, its parameters, its state dataset in every trajectory file.
  const auto rows = Sql(dir / "run/results.sqlite",
                        "SELECT \"robot.stiffness\", amplitude, pred_error, trajectory FROM results "
                        "JOIN trials USING (key) ORDER BY 1");
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& r : rows) {
    EXPECT_GT(std::stod(r[1]), 0.0) << "amplitude";
    EXPECT_TRUE(std::isfinite(std::stod(r[2]))) << "pred_error";
    const auto data = AllDatasets(dir / "run" / r[3]);
    ASSERT_TRUE(data.count("world/spring")) << r[3];
    EXPECT_EQ(data.at("world/spring").size(), 2000u * 2u);  // 20 s at 100 Hz, velocity and position
  }

  // The same study again is bit-identical (a fresh directory, one thread).
  req.out_dir = (dir / "again").string();
  req.threads = 1;
  RunStudy(req, quiet);
  EXPECT_EQ(Sql(dir / "again/results.sqlite", "SELECT key, amplitude, pred_error FROM results ORDER BY key"),
            Sql(dir / "run/results.sqlite", "SELECT key, amplitude, pred_error FROM results ORDER BY key"));
  fs::remove_all(dir);
}

TEST(Registry, AKindIsGoneWhenItsRegistrationEndsAndNamesAreUnique) {
  {
    const KindRegistration r = RegisterRobotKind(SpringKind());
    EXPECT_NE(FindRobotKind("spring"), nullptr);
    EXPECT_THROW((void)RegisterRobotKind(SpringKind()), std::logic_error);
    EXPECT_THROW((void)RegisterRobotKind(
                     MakeKind<RobotKind, Spring>("robot", "rover", [](auto& v, auto& p) { VisitSpring(v, p); })),
                 std::logic_error);
  }
  EXPECT_EQ(FindRobotKind("spring"), nullptr);
  EXPECT_EQ(GetSchema()->Field("robot.stiffness", "spring"), nullptr);
  EXPECT_EQ(SpecReferenceMarkdown().find("\"spring\""), std::string::npos);
  // The built-in kinds, in their documented order.
  std::vector<std::string> names;
  for (const auto& k : RobotKinds()) names.push_back(k->name);
  EXPECT_EQ(names, (std::vector<std::string>{"toy1d", "pendulum", "rover", "sphere", "hexapod", "wentelteefje"}));
}
