// task.kind = "virtual_leg" (docs/rl.md "Walking with a virtual leg"): the agent's two-degree-of-
// freedom body mapped onto the hexapod's tripods, its sensors and state, the reward from the
// low-passed speed, the refusal of a robot without two-axis servo legs, and a learning run on the
// hexapod that is bit-identical on one and two threads.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "homeo/kinds/registry.h"
#include "homeo/robots/physics.h"
#include "util.h"

using namespace homeo_test;
using homeo::engine::ParamSet;
using homeo::engine::StateLayout;

namespace {

struct Made {
  std::shared_ptr<const homeo::engine::RobotConfig> robot;
  std::unique_ptr<homeo::engine::Task> task;
  std::unique_ptr<StateLayout> layout;
};

Made MakeTask(const ParamSet& params) {
  homeo::robots::PrepareThreadForPhysics();
  Made m;
  m.robot = homeo::engine::FindRobotKind("hexapod")->bind(params);
  homeo::Rng rng(0);
  const auto world = m.robot->MakeWorld(rng);
  m.layout = std::make_unique<StateLayout>(world->StateGroups());
  m.task = homeo::engine::FindTaskKind("virtual_leg")->bind(params)->MakeTask(*m.robot, *m.layout);
  return m;
}

}  // namespace

TEST(VirtualLeg, TheVirtualLegDrivesTheTripodsInAntiPhaseAndSensesTheFrontLeftLeg) {
  Made m = MakeTask({});
  auto& task = *m.task;
  EXPECT_EQ(task.AgentSensors(12), 2);
  EXPECT_EQ(task.AgentMotors(12), 2);
  Eigen::VectorXd a(2), y;
  a << 0.3, -0.2;
  task.MapMotors(a, y);
  ASSERT_EQ(y.size(), 12);
  // Legs FL, FR, ML, MR, RL, RR; motor 2l up/down, 2l+1 front/back; tripod A = FL, MR, RL.
  const double sign[6] = {+1, -1, -1, +1, +1, -1};
  for (int l = 0; l < 6; ++l) {
    EXPECT_EQ(y[2 * l], sign[l] * 0.3) << "leg " << l;
    EXPECT_EQ(y[2 * l + 1], sign[l] * -0.2) << "leg " << l;
  }
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(12, 0.0, 1.1), ax;
  task.MapSensors(x, ax);
  EXPECT_EQ(ax, (Eigen::VectorXd(2) << x[0], x[1]).finished());
}

TEST(VirtualLeg, RewardIsTheLowPassedSpeedOverVRefClipped) {
  Made m = MakeTask({{"task.v_ref", 0.2}, {"task.speed_tau", 0.0}});
  const Eigen::Index vx = m.layout->Column("world/velocity", "vx"), vy = m.layout->Column("world/velocity", "vy");
  Eigen::VectorXd state = Eigen::VectorXd::Zero(m.layout->size()), x = Eigen::VectorXd::Zero(12), s(2);
  double r = 0;
  state[vx] = 0.06, state[vy] = 0.08;  // 0.1 m/s
  m.task->Observe(state, x, s, r);
  EXPECT_DOUBLE_EQ(r, 0.5);
  state[vx] = 0.3;
  m.task->Observe(state, x, s, r);
  EXPECT_EQ(r, 1.0);
  // With speed_tau = 1 s and the 0.02 s RL step the velocity approaches a step by 2 % per step.
  Made f = MakeTask({{"task.v_ref", 1.0}, {"task.speed_tau", 1.0}});
  state.setZero();
  f.task->Observe(state, x, s, r);
  EXPECT_EQ(r, 0.0);
  state[vx] = 0.5;
  f.task->Observe(state, x, s, r);
  EXPECT_NEAR(r, 0.5 * 0.02, 1e-15);
  f.task->Observe(state, x, s, r);
  EXPECT_NEAR(r, 0.5 * (1 - 0.98 * 0.98), 1e-15);
  // The signed forward reward keeps its sign, clipped to [−1, 1].
  Made g = MakeTask({{"task.reward", std::string("forward")}, {"task.v_ref", 0.1}, {"task.speed_tau", 0.0}});
  state.setZero();
  state[g.layout->Column("world/velocity", "v_forward")] = -0.05;
  g.task->Observe(state, x, s, r);
  EXPECT_DOUBLE_EQ(r, -0.5);
  state[g.layout->Column("world/velocity", "v_forward")] = -5;
  g.task->Observe(state, x, s, r);
  EXPECT_EQ(r, -1.0);
  // The state is the front-left leg's two sensors.
  x[0] = 0.25, x[1] = -0.75;
  g.task->Observe(state, x, s, r);
  EXPECT_EQ(s, (Eigen::VectorXd(2) << 0.25, -0.75).finished());
}

TEST(VirtualLeg, PretrainingOnTheHexapodRunsAndIsBitIdenticalAcrossThreads) {
  const fs::path d = TempDir("vleg");
  Write(d / "s.toml",
        "[study]\nname = \"vleg\"\nseed = 2\nrepetitions = 2\n[robot]\nkind = \"hexapod\"\n"
        "[controller]\nkind = \"hk_actor_critic\"\nmode = \"pretrain\"\npretrain_time = 4.0\n"
        "prop_threshold = \"mean_visited\"\neps_c = 0.1\n[model]\nkind = \"linear\"\neps_a = 0.05\n"
        "[task]\nkind = \"virtual_leg\"\nepisodes = 4\nepisode_time = 2.0\nrecord_every = 2\n");
  const auto [ea, eb] = EpisodesOnOneAndTwoThreads(d / "s.toml", d);
  ASSERT_EQ(ea.size(), 8u);
  EXPECT_EQ(ea, eb);
  for (const auto& row : ea) EXPECT_EQ(row[4], "100");
  // The switch happened after 4 s = 200 RL steps, in the third episode; y is the robot's 12 motors.
  const auto files = Sql(d / "one" / "results.sqlite", "SELECT trajectory FROM trials");
  ASSERT_EQ(files.size(), 2u);
  const auto sets = AllDatasets(d / "one" / files[0][0]);
  ASSERT_TRUE(sets.count("rl/propagation"));
  EXPECT_EQ(sets.at("rl/propagation")[sets.at("rl/propagation").size() - 3], 200.0);
  ASSERT_TRUE(sets.count("y"));
  EXPECT_EQ(sets.at("y").size() % 12, 0u);
}

TEST(VirtualLeg, ARobotWithoutTwoAxisLegsIsRefusedAtSpecTime) {
  const fs::path d = TempDir("vleg-bad");
  Write(d / "s.toml",
        "[study]\nname = \"bad\"\n[robot]\nkind = \"pendulum\"\n[controller]\nkind = \"actor_critic\"\n"
        "[task]\nkind = \"virtual_leg\"\n");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("task.kind"), std::string::npos) << r.output;
}
