// Learning runs end to end (docs/rl.md "Tasks and episodes"): the swing-up task's bookkeeping
// against a hand-made controller and a forced spin, the episodes table and view, the learning
// metrics, determinism across threads, the actor-critic's improvement over its first episodes,
// and the spec's refusals.

#include <gtest/gtest.h>

#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "homeo/kinds/registry.h"
#include "homeo/run/study.h"
#include "util.h"

using namespace homeo_test;

namespace {

double Num(const std::string& s) { return std::stod(s); }

}  // namespace

// The energy pump (a hand-made swing-up and PD hold) is the positive control: from uniformly
// random starts it swings up within a few seconds and holds the pendulum, so t_up comes close
// to the 20 s episode (docs/rl.md: a mean of about 18.9 s over 300 starts for such a controller).
TEST(Learning, EnergyPumpSwingsUpFromEveryStart) {
  const fs::path d = TempDir("pump");
  Write(d / "s.toml",
        "[study]\nname = \"pump\"\nrepetitions = 2\n[robot]\nkind = \"pendulum\"\n"
        "[controller]\nkind = \"energy_pump\"\n[task]\nkind = \"swing_up\"\nepisodes = 25\n");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto db = d / "run" / "results.sqlite";
  const Rows per = Sql(db, "SELECT count(*), sum(failed), min(t_up), avg(t_up), max(episode) FROM episodes");
  ASSERT_EQ(per.size(), 1u);
  EXPECT_EQ(per[0][0], "50");
  EXPECT_EQ(per[0][1], "0");
  EXPECT_EQ(per[0][4], "24");
  EXPECT_GT(Num(per[0][2]), 12.0);
  EXPECT_GT(Num(per[0][3]), 16.0);
  EXPECT_LE(Num(per[0][3]), 20.0);
  // The learning metrics of each run: every episode succeeds, so the criterion (10) is met at 10.
  const Rows m = Sql(db, "SELECT episodes_to_criterion, successes, failures, late_t_up > 15 FROM results");
  ASSERT_EQ(m.size(), 2u);
  for (const auto& row : m) EXPECT_EQ(row, (std::vector<std::string>{"10", "25", "0", "1"}));
}

// A constant full command on a pendulum without gravity and friction spins it up (a test kind,
// registered here; the exact rk4 plant): the hanging start θ₀ = π is −π in [−π, π), so θ_acc =
// −π + 2.5·t² passes 5π after 2.746 s, at RL step 138; then the penalty second's 50
// steps of reward −1 (the failing step's included) follow and the episode ends after 187 steps;
// t_up stops counting at the failure.
namespace {

struct PushParams {
  double command = 1.0;
};

class Push final : public homeo::learners::EpisodicAgent {
 public:
  explicit Push(double c) : c_(c) {}
  void BeginEpisode() override {}
  void Step(const Eigen::VectorXd&, const Eigen::VectorXd&, double, Eigen::VectorXd& y) override { y[0] = c_; }
  void EndEpisode(const Eigen::VectorXd&, double) override {}
  double Value(const Eigen::VectorXd&) const override { return 0; }
  void Policy(const Eigen::VectorXd&, Eigen::VectorXd& y) const override { y[0] = c_; }
  double LastValue() const override { return 0; }
  double LastTdError() const override { return 0; }
  double LastSigma() const override { return 0; }
  std::vector<homeo::learners::NamedMatrix> Parameters() const override { return {}; }
  bool Finite() const override { return true; }
  void VisitState(homeo::learners::StateArchive& a) override { a.Tag("push"); }  // no mutable state

 private:
  double c_;
};

class PushConfig final : public homeo::engine::ControllerConfigOf<PushParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<homeo::learners::Controller> MakeController(int, int, const homeo::engine::ModelConfig*,
                                                              homeo::Rng&) const override {
    throw std::logic_error("episodic only");
  }
  std::unique_ptr<homeo::learners::EpisodicAgent> MakeAgent(int, int, const std::vector<homeo::engine::StateAxis>&,
                                                            double, const homeo::engine::ModelConfig*,
                                                            homeo::Rng&) const override {
    return std::make_unique<Push>(params.command);
  }
};

class Quiet final : public homeo::engine::RunObserver {};

}  // namespace

TEST(Learning, AFailedEpisodeGetsThePenaltySecondThenEnds) {
  using namespace homeo::engine;
  auto kind = MakeKind<ControllerKind, PushConfig>(
      "controller", "push", [](auto& v, auto& p) { v.Real("command", p.command, -1, 1, "", "the constant command"); });
  kind.episodic = true;
  const KindRegistration registered = RegisterControllerKind(std::move(kind));
  const fs::path d = TempDir("spin");
  Write(d / "s.toml",
        "[study]\nname = \"spin\"\n[robot]\nkind = \"pendulum\"\nintegrator = \"rk4\"\ngravity = 0.0\nfriction = 0.0\n"
        "sensor_noise = 0.0\n[controller]\nkind = \"push\"\n[task]\nkind = \"swing_up\"\nepisodes = 2\nstart = "
        "\"hanging\"\n");
  RunRequest req;
  req.spec_path = (d / "s.toml").string();
  req.out_dir = (d / "run").string();
  req.threads = 1;
  Quiet quiet;
  const RunSummary s = RunStudy(req, quiet);
  EXPECT_EQ(s.counts.done, 1);
  const Rows rows =
      Sql(d / "run" / "results.sqlite", "SELECT episode, failed, episode_steps, t_up, return FROM episodes");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    EXPECT_EQ(row[1], "1");
    EXPECT_EQ(row[2], "187") << "RL steps until the failure (138) plus 49 more of the penalty second";
    // Before the failure it passed upright three times, fast: about 0.57 s within π/4 in all.
    EXPECT_GT(Num(row[3]), 0.0);
    EXPECT_LT(Num(row[3]), 1.0);
  }
  EXPECT_EQ(std::vector<std::string>(rows[0].begin() + 1, rows[0].end()),
            std::vector<std::string>(rows[1].begin() + 1, rows[1].end()))
      << "no noise, the same start: the same episode";
  fs::remove_all(d);
}

// The same learning runs on one and two threads give bit-identical episodes and metrics, and
// the quick actor-critic learning run improves: its late episodes are upright longer than its
// first ones.
TEST(Learning, ActorCriticImprovesAndIsBitIdenticalAcrossThreads) {
  const fs::path d = TempDir("ac");
  const auto spec = std::string(HOMEO_SOURCE_DIR) + "/studies/rl-doya-pendulum-quick.toml";
  const auto a = Homeo("run " + spec + " --threads 1 --out " + (d / "one").string());
  ASSERT_EQ(a.code, 0) << a.output;
  const auto b = Homeo("run " + spec + " --threads 2 --out " + (d / "two").string());
  ASSERT_EQ(b.code, 0) << b.output;
  const std::string q = "SELECT trial_key, episode, return, t_up, failed, steps FROM episode_rows ORDER BY 1, 2";
  const Rows ea = Sql(d / "one" / "results.sqlite", q), eb = Sql(d / "two" / "results.sqlite", q);
  ASSERT_EQ(ea.size(), 1200u);
  EXPECT_EQ(ea, eb);
  const std::string m = "SELECT trial_key, name, value FROM metrics ORDER BY 1, 2";
  EXPECT_EQ(Sql(d / "one" / "results.sqlite", m), Sql(d / "two" / "results.sqlite", m));
  const Rows early = Sql(d / "one" / "results.sqlite", "SELECT avg(t_up) FROM episodes WHERE episode < 100");
  const Rows late = Sql(d / "one" / "results.sqlite", "SELECT avg(t_up) FROM episodes WHERE episode >= 500");
  std::cout << "mean t_up: episodes 0-99 " << early[0][0] << " s, episodes 500-599 " << late[0][0] << " s\n";
  EXPECT_GT(Num(late[0][0]), Num(early[0][0]) + 3.0);
  // The trajectory holds the recorded episodes and the value and policy maps.
  const auto files = Sql(d / "one" / "results.sqlite", "SELECT trajectory FROM trials");
  ASSERT_EQ(files.size(), 2u);
  const auto sets = AllDatasets(d / "one" / files[0][0]);
  for (const char* name : {"t", "episode", "rl/state", "y", "rl/reward", "rl/value", "rl/critic_w", "rl/actor_w",
                           "rl/value_map", "rl/policy_map"})
    EXPECT_TRUE(sets.count(name)) << name;
  // Episodes 0, 200, 400 and 599 are recorded: their rows carry their episode numbers.
  std::set<double> recorded(sets.at("episode").begin(), sets.at("episode").end());
  EXPECT_EQ(recorded, (std::set<double>{0, 200, 400, 599}));
  // The report draws the learning curves and the maps.
  const auto rep = Homeo("report " + (d / "one").string());
  ASSERT_EQ(rep.code, 0) << rep.output;
  const std::string md = ReadAll(d / "one" / "report" / "report.md");
  EXPECT_NE(md.find("Learning curves"), std::string::npos) << md;
  EXPECT_NE(md.find("Learned value"), std::string::npos) << md;
}

TEST(Learning, TheSpecRefusesATaskOnTheWrongRobot) {
  const fs::path d = TempDir("wrong");
  Write(d / "s.toml",
        "[study]\nname = \"w\"\n[robot]\nkind = \"rover\"\n[controller]\nkind = \"actor_critic\"\n"
        "[task]\nkind = \"swing_up\"\n");
  const auto r = Homeo("plan " + (d / "s.toml").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(
      r.output.find("expected robot.kind \"pendulum\" for task.kind = \"swing_up\", found robot.kind = \"rover\""),
      std::string::npos)
      << r.output;
  // A trace faster than the RL step is refused before anything runs.
  Write(d / "k.toml",
        "[study]\nname = \"k\"\n[robot]\nkind = \"pendulum\"\n[controller]\nkind = \"actor_critic\"\n"
        "kappa = 0.01\n[task]\nkind = \"swing_up\"\n");
  const auto k = Homeo("plan " + (d / "k.toml").string());
  EXPECT_EQ(k.code, 2) << k.output;
  EXPECT_NE(k.output.find("k.toml:7:9: controller.kappa: expected at least the task's RL step 0.02 s, found 0.01"),
            std::string::npos)
      << k.output;
  // A task key without an episodic controller is refused like a model key without a model.
  Write(d / "t.toml", "[study]\nname = \"t\"\n[robot]\nkind = \"pendulum\"\n[task]\nepisodes = 3\n");
  const auto t = Homeo("plan " + (d / "t.toml").string());
  EXPECT_EQ(t.code, 2) << t.output;
  EXPECT_NE(t.output.find("task"), std::string::npos) << t.output;
}
