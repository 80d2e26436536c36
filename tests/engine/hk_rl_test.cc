// controller.kind = "hk_actor_critic" (docs/rl.md "Homeokinesis inside the actor-critic"): the
// agent's wiring against an independent homeokinetic controller fed the same sensors (HK-RL and
// the pre-training phase), the switch at the set time with the propagation rule and its
// mean-visited threshold, and whole learning runs bit-identical on one and two threads.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "homeo/kinds/registry.h"
#include "homeo/learners/actor_critic.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/robots/physics.h"
#include "util.h"

using namespace homeo_test;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using homeo::Rng;
using homeo::engine::ParamSet;
using homeo::engine::StateAxis;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDt = 0.02;

const std::vector<StateAxis> kAxes = {{"theta", -kPi, kPi, true}, {"omega", -2 * kPi, 2 * kPi, false}};

struct Made {
  // The learner keeps a reference to its generator (as in a learning run, where it lives for the
  // run): it is held here, before the agent that uses it.
  std::unique_ptr<Rng> rng = std::make_unique<Rng>(42), ref_rng = std::make_unique<Rng>(42);
  std::unique_ptr<homeo::learners::EpisodicAgent> agent;
  std::unique_ptr<homeo::learners::HomeokineticController> reference;  // the same HK, alone
};

// The agent from its spec keys, and the homeokinetic controller it should contain, built from
// the same keys and model.
Made Make(ParamSet params) {
  params["controller.eps_c"] = 0.1;
  params["model.eps_a"] = 0.05;
  const auto controller = homeo::engine::FindControllerKind("hk_actor_critic");
  const auto model = homeo::engine::FindModelKind("linear");
  EXPECT_TRUE(controller && model && controller->episodic && controller->has_model);
  const auto cc = controller->bind(params);
  const auto mc = model->bind(params);
  Made m;
  m.agent = cc->MakeAgent(3, 1, kAxes, kDt, mc.get(), *m.rng);
  homeo::learners::HomeokineticParams hp;
  hp.eps_c = 0.1;
  hp.n = 3;
  hp.m = 1;
  m.reference = std::make_unique<homeo::learners::HomeokineticController>(hp, mc->MakeModel(3, 1, *m.ref_rng));
  return m;
}

const MatrixXd& Param(const homeo::learners::EpisodicAgent& a, const std::string& name) {
  for (const auto& nm : a.Parameters())
    if (nm.name == name) return *nm.value;
  ADD_FAILURE() << "no parameter " << name;
  static const MatrixXd none;
  return none;
}

// A pendulum-like stream of sensors, states and rewards (no physics needed for the wiring).
struct Stream {
  Rng rng{7};
  double theta = 2.0, omega = 0.0;
  void Next(VectorXd& x, VectorXd& s, double& r) {
    omega += rng.Uniform(-0.3, 0.3);
    theta += omega * kDt;
    x = (VectorXd(3) << std::sin(theta), std::cos(theta), omega / 2).finished();
    s = (VectorXd(2) << std::remainder(theta, 2 * kPi), omega).finished();
    r = std::cos(theta);
  }
};

}  // namespace

// U19 in the engine: the homeokinetic part is exactly a homeokinetic controller on the robot's
// sensors, learning from its own commands (its model matches the stand-alone one bit for bit
// although the applied command differs), and the first command is s(σ·y_HK) with A = 0.
TEST(HkActorCritic, DualModeProbesWithTheHomeokineticCommandAndTheModelLearnsFromIt) {
  Made m = Make({{"controller.mode", std::string("dual")}, {"controller.v0", -1.0}, {"controller.sigma0", 0.5}});
  auto& agent = *m.agent;
  Stream st;
  VectorXd x, s, y(1), y_ref(1);
  double r = 0;
  agent.BeginEpisode();
  int differ = 0;
  for (int k = 0; k < 300; ++k) {
    st.Next(x, s, r);
    agent.Step(x, s, r, y);
    m.reference->Step(x, y_ref);
    if (k == 0) {
      EXPECT_EQ(y[0], homeo::learners::Squash(0.25 * y_ref[0]));  // V = 0 ⇒ σ = σ₀/2
    }
    differ += y[0] != y_ref[0];
    EXPECT_GT(agent.LastSigma(), 0.0);
  }
  EXPECT_GT(differ, 290) << "the applied command should not be the homeokinetic one";
  EXPECT_EQ(Param(agent, "hk/model/A"), m.reference->A());
  EXPECT_EQ(Param(agent, "hk/controller/C"), m.reference->C());
  // The actor learned from δ·y_HK: its weights moved.
  EXPECT_GT(Param(agent, "rl/actor_w").cwiseAbs().maxCoeff(), 0.0);
}

// probe_tau: the actor's probe is y_HK less its running mean ȳ ← ȳ + (Δt/probe_tau)(y_HK − ȳ)
// from 0. With the actor and critic frozen (A = 0, V = 0, so σ = σ₀/2) the command is
// s(σ₀/2·(y_HK − ȳ)) at every step, ȳ kept across episodes; the homeokinetic part is unchanged.
TEST(HkActorCritic, ProbeTauCentresTheProbeOnItsRunningMean) {
  constexpr double kTau = 0.5;
  Made m = Make({{"controller.mode", std::string("dual")},
                 {"controller.v0", -1.0},
                 {"controller.sigma0", 0.5},
                 {"controller.actor_rate", 0.0},
                 {"controller.critic_rate", 0.0},
                 {"controller.probe_tau", kTau}});
  auto& agent = *m.agent;
  Stream st;
  VectorXd x, s, y(1), y_ref(1);
  double r = 0, mean = 0, centred_sum = 0, raw_sum = 0;
  for (int ep = 0; ep < 2; ++ep) {
    agent.BeginEpisode();
    for (int k = 0; k < 200; ++k) {
      st.Next(x, s, r);
      agent.Step(x, s, r, y);
      m.reference->Step(x, y_ref);
      mean += kDt / kTau * (y_ref[0] - mean);
      ASSERT_EQ(y[0], homeo::learners::Squash(0.25 * (y_ref[0] - mean))) << "episode " << ep << " step " << k;
      centred_sum += y_ref[0] - mean;
      raw_sum += y_ref[0];
    }
    agent.EndEpisode(s, r);
  }
  EXPECT_EQ(Param(agent, "hk/controller/C"), m.reference->C());
  // The stream's y_HK has a mean away from 0, which the centred probe does not.
  EXPECT_LT(std::abs(centred_sum), 0.5 * std::abs(raw_sum)) << centred_sum << " " << raw_sum;
}

// Pre-training: before the set time the robot gets the homeokinetic command itself and σ is
// reported 0; at the switch every visited basis' actor column is kept or negated by the sign
// of V(c_k) − threshold, the threshold being the mean value over the pre-training states under
// the critic of the switch; afterwards the actor-critic acts with its noise.
TEST(HkActorCritic, PretrainFollowsHomeokinesisThenPropagatesAndSwitchesAtTheSetTime) {
  constexpr int kPhase1 = 150;
  Made m = Make({{"controller.mode", std::string("pretrain")},
                 {"controller.pretrain_time", kPhase1 * kDt},
                 {"controller.prop_threshold", std::string("mean_visited")},
                 {"controller.v0", -1.0}});
  auto& agent = *m.agent;
  Stream st;
  VectorXd x, s, y(1), y_ref(1);
  double r = 0;
  std::vector<VectorXd> states;
  agent.BeginEpisode();
  for (int k = 0; k < kPhase1; ++k) {
    st.Next(x, s, r);
    agent.Step(x, s, r, y);
    m.reference->Step(x, y_ref);
    ASSERT_EQ(y[0], y_ref[0]) << "step " << k;
    EXPECT_EQ(agent.LastSigma(), 0.0);
    states.push_back(s);
  }
  const MatrixXd& prop = Param(agent, "rl/propagation");
  EXPECT_TRUE(std::isnan(prop(0, 0)));
  st.Next(x, s, r);
  agent.EndEpisode(s, r);
  const MatrixXd actor_before = Param(agent, "rl/actor_w");
  EXPECT_GT(actor_before.cwiseAbs().maxCoeff(), 0.0) << "the fit should have moved the actor";
  // The critic at the switch: the episode's first step makes no TD update, so the values read
  // after it are those the rule used.
  agent.BeginEpisode();
  st.Next(x, s, r);
  agent.Step(x, s, r, y);
  EXPECT_EQ(prop(0, 0), kPhase1);
  double mean = 0;
  for (const auto& v : states) mean += agent.Value(v);
  mean /= kPhase1;
  EXPECT_NEAR(prop(0, 1), mean, 1e-12);
  // Which columns flipped: exactly the visited bases (activation summed over the pre-training
  // states ≥ 1) whose centre value lies below the threshold.
  homeo::learners::Ngnet net({{15, -kPi, kPi, true}, {15, -2 * kPi, 2 * kPi, false}});
  VectorXd visits = VectorXd::Zero(net.Size()), b;
  for (const auto& v : states) {
    net.Activations(v, b);
    visits += b;
  }
  const MatrixXd& actor_after = Param(agent, "rl/actor_w");
  int negated = 0, expected = 0;
  for (int k = 0; k < net.Size(); ++k) {
    const bool flip = visits[k] >= 1.0 && agent.Value(net.Centre(k)) < prop(0, 1);
    expected += flip;
    if (actor_after(0, k) == -actor_before(0, k) && actor_before(0, k) != 0) ++negated;
    EXPECT_EQ(actor_after(0, k), flip ? -actor_before(0, k) : actor_before(0, k)) << "basis " << k;
  }
  EXPECT_EQ(prop(0, 2), expected);
  EXPECT_GT(expected, 0);
  EXPECT_EQ(negated, expected);
  EXPECT_GT(agent.LastSigma(), 0.0);
}

// Whole learning runs of both modes are bit-identical on one and two threads.
TEST(HkActorCritic, LearningRunsAreBitIdenticalAcrossThreads) {
  const fs::path d = TempDir("hkrl");
  Write(d / "s.toml",
        "[study]\nname = \"hkrl\"\nseed = 3\nrepetitions = 2\n[robot]\nkind = \"pendulum\"\nintegrator = \"rk4\"\n"
        "[controller]\nkind = \"hk_actor_critic\"\nv0 = -1.0\neps_c = 0.1\npretrain_time = 60.0\n"
        "[model]\nkind = \"linear\"\neps_a = 0.05\n[task]\nkind = \"swing_up\"\nepisodes = 20\nrecord_every = 10\n"
        "[sweep.grid]\n\"controller.mode\" = [\"dual\", \"pretrain\"]\n");
  const auto a = Homeo("run " + (d / "s.toml").string() + " --threads 1 --out " + (d / "one").string());
  ASSERT_EQ(a.code, 0) << a.output;
  const auto b = Homeo("run " + (d / "s.toml").string() + " --threads 2 --out " + (d / "two").string());
  ASSERT_EQ(b.code, 0) << b.output;
  const std::string q = "SELECT trial_key, episode, return, t_up, failed, steps FROM episode_rows ORDER BY 1, 2";
  const Rows ea = Sql(d / "one" / "results.sqlite", q), eb = Sql(d / "two" / "results.sqlite", q);
  ASSERT_EQ(ea.size(), 80u);
  EXPECT_EQ(ea, eb);
  const std::string m = "SELECT trial_key, name, value FROM metrics ORDER BY 1, 2";
  EXPECT_EQ(Sql(d / "one" / "results.sqlite", m), Sql(d / "two" / "results.sqlite", m));
  const auto files = Sql(d / "one" / "results.sqlite", "SELECT trajectory FROM trials");
  ASSERT_EQ(files.size(), 4u);
  for (const auto& f : files) {
    const auto sets = AllDatasets(d / "one" / f[0]);
    for (const char* name : {"rl/critic_w", "rl/actor_w", "hk/controller/C", "hk/model/A"})
      EXPECT_TRUE(sets.count(name)) << name;
  }
}

// The hexapod of Fig 5.13 (docs/rl.md "HK-RL on the hexapod"): task.kind = "walk" with
// state = "joints" gives one (angle, rate) part per hip axis, the agent senses the 12 angles, and
// the actor-critic's network is factored (12 parts of 15 × 15 bases, each actor on its own part).
TEST(HkActorCritic, HexapodWalkStateHasOnePartPerJoint) {
  homeo::robots::PrepareThreadForPhysics();
  const ParamSet params = {{"robot.sense_rates", true}, {"task.state", std::string("joints")}};
  const auto robot = homeo::engine::FindRobotKind("hexapod")->bind(params);
  Rng rng(0);
  const auto world = robot->MakeWorld(rng);
  ASSERT_EQ(world->SensorCount(), 24);
  const homeo::engine::StateLayout layout(world->StateGroups());
  const auto task_config = homeo::engine::FindTaskKind("walk")->bind(params);
  const auto task = task_config->MakeTask(*robot, layout);
  const auto axes = task_config->State();
  ASSERT_EQ(axes.size(), 24u);
  for (int j = 0; j < 12; ++j) {
    EXPECT_EQ(axes[2 * j].group, j);
    EXPECT_EQ(axes[2 * j + 1].group, j);
  }
  EXPECT_EQ(task->AgentSensors(24), 12);
  EXPECT_EQ(task->AgentMotors(12), 12);
  VectorXd x = VectorXd::LinSpaced(24, -0.9, 0.9), ax, s(24), state = VectorXd::Zero(layout.size());
  task->MapSensors(x, ax);
  EXPECT_EQ(ax, x.head(12));
  double r = 0;
  task->Observe(state, x, s, r);
  for (int j = 0; j < 12; ++j) {
    EXPECT_EQ(s[2 * j], x[j]);
    EXPECT_EQ(s[2 * j + 1], x[12 + j]);
  }
  // The agents' networks: 12 parts of 225 bases; the actor's weights outside its part stay 0.
  const auto model = homeo::engine::FindModelKind("linear")->bind(params);
  for (const char* kind : {"actor_critic", "hk_actor_critic"}) {
    const auto cc = homeo::engine::FindControllerKind(kind)->bind({{"controller.init_weights", 0.01}});
    Rng arng(1);
    const auto agent = cc->MakeAgent(12, 12, axes, 0.02, model.get(), arng);
    const auto p = agent->Parameters();
    const auto actor = std::find_if(p.begin(), p.end(), [](const auto& nm) { return nm.name == "rl/actor_w"; });
    ASSERT_NE(actor, p.end()) << kind;
    ASSERT_EQ(actor->value->rows(), 12) << kind;
    ASSERT_EQ(actor->value->cols(), 12 * 225) << kind;
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12 * 225; ++i)
        if (i / 225 != j) {
          ASSERT_EQ((*actor->value)(j, i), 0.0) << kind << " " << j << " " << i;
        }
  }
}

// A per-joint state needs the rate sensors; the pre-training mode's propagation rule needs a
// product network: both refused at spec time. A short HK-RL run on the hexapod is bit-identical
// on one and two threads.
TEST(HkActorCritic, HexapodWalkRunsAndIsRefusedWhereItCannotWork) {
  const fs::path d = TempDir("hkrl-hex");
  const std::string head = "[study]\nname = \"hex\"\nseed = 4\nrepetitions = 2\n[robot]\nkind = \"hexapod\"\n";
  const std::string tail =
      "[model]\nkind = \"linear\"\neps_a = 0.05\n[controller]\nkind = \"hk_actor_critic\"\neps_c = 0.1\n"
      "[task]\nkind = \"walk\"\nstate = \"joints\"\nreward = \"abs_forward\"\nepisodes = 3\nepisode_time = 2.0\n"
      "start_range = 0.5\n";
  Write(d / "a.toml", head + tail);
  auto r = Homeo("run " + (d / "a.toml").string() + " --out " + (d / "a").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("task.state: expected a robot of 12 joint angles, their 12 rates"), std::string::npos)
      << r.output;
  Write(d / "b.toml", head + "sense_rates = true\n" + tail + "[sweep.grid]\n\"controller.mode\" = [\"pretrain\"]\n");
  r = Homeo("run " + (d / "b.toml").string() + " --out " + (d / "b").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("controller.mode: expected \"dual\" for a task state of several parts"), std::string::npos)
      << r.output;
  Write(d / "s.toml", head + "sense_rates = true\n" + tail);
  const auto [ea, eb] = EpisodesOnOneAndTwoThreads(d / "s.toml", d);
  ASSERT_EQ(ea.size(), 6u);
  EXPECT_EQ(ea, eb);
  const std::string m = "SELECT trial_key, name, value FROM metrics ORDER BY 1, 2";
  EXPECT_EQ(Sql(d / "one" / "results.sqlite", m), Sql(d / "two" / "results.sqlite", m));
}
