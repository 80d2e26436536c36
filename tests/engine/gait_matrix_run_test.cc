// controller.kind = "gait_matrix" with task.kind = "walk" (thesis Sec 5.4, docs/gait-matrix.md):
// the designed tripod matrix walks the hexapod forward and its transpose (the rotation by −φ)
// walks it backward; the four phases run in their order, each closed loop is y = clip(g·W·x)
// with the recorded matrix and gain, W_B is frozen after the designed phase and W̄_C after the
// explore phase; a schedule that does not fill the episodes and a robot of the wrong size are
// refused at spec time; whole runs are bit-identical on one and two threads.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "homeo/learners/gait_matrix.h"
#include "util.h"

using namespace homeo_test;

namespace {

const char* kHeader =
    "[study]\nname = \"gait\"\nseed = 5\n[robot]\nkind = \"hexapod\"\n[model]\neps_a = 0.05\n"
    "[controller]\nkind = \"gait_matrix\"\nphi = 2.0\nrho = 10.0\neps_c = 0.1\n";

// Row k of a recorded m-column series.
std::vector<double> RowOf(const std::vector<double>& series, std::size_t cols, std::size_t k) {
  return {series.begin() + static_cast<long>(k * cols), series.begin() + static_cast<long>((k + 1) * cols)};
}

Eigen::MatrixXd Snapshot(const std::vector<double>& series, std::size_t k) {  // 12 × 12, row-major
  Eigen::MatrixXd w(12, 12);
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 12; ++c) w(r, c) = series[k * 144 + static_cast<std::size_t>(r * 12 + c)];
  return w;
}

}  // namespace

// The sense of the leg cycle decides the walking direction: the designed matrix (rotation by +φ
// on each leg's up/down and front/back axes) walks forward, the rotation by −φ (its transpose)
// backward. 20 s from a random start, two seeds each.
TEST(GaitMatrixRun, DesignedTripodWalksForwardAndItsTransposeBackward) {
  const fs::path d = TempDir("gait-walk");
  Write(d / "s.toml", std::string(kHeader) +
                          "designed_episodes = 1\nlearned_episodes = 0\nexplore_episodes = 0\n"
                          "reward_learned_episodes = 0\n[task]\nkind = \"walk\"\nepisodes = 1\nepisode_time = 20.0\n"
                          "start_range = 0.5\nrecord_every = 0\n[sweep.grid]\n\"controller.phi\" = [2.0, -2.0]\n");
  std::string spec = ReadAll(d / "s.toml");
  spec.replace(spec.find("seed = 5"), 8, "seed = 5\nrepetitions = 2");
  Write(d / "s.toml", spec);
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const Rows rows = Sql(d / "run" / "results.sqlite",
                        "SELECT \"controller.phi\", return / 20 FROM episodes ORDER BY \"controller.phi\"");
  ASSERT_EQ(rows.size(), 4u);
  double forward = 0, backward = 0;
  for (const auto& row : rows) {
    const double phi = std::stod(row[0]), reward = std::stod(row[1]);
    // Every run moves the way its rotation turns, by more than 0.1 · v_ref = 0.03 m/s (of 12 seeds
    // measured per sense, the slowest forward run made 0.27 and the slowest backward one −0.77).
    if (phi > 0) {
      EXPECT_GT(reward, 0.1) << "phi " << phi;
      forward += reward / 2;
    } else {
      EXPECT_LT(reward, -0.1) << "phi " << phi;
      backward += reward / 2;
    }
  }
  EXPECT_GT(forward, 0.3);
  EXPECT_LT(backward, -0.3);
}

// One episode per phase: the recorded matrices and gains, and each closed loop's command
// reproduced from the recorded sensors.
TEST(GaitMatrixRun, PhasesRunInOrderWithTheirMatricesAndGains) {
  const fs::path d = TempDir("gait-phases");
  Write(d / "s.toml", std::string(kHeader) +
                          "[task]\nkind = \"walk\"\nepisodes = 6\nepisode_time = 4.0\n"
                          "start_range = 0.5\n");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto files = Sql(d / "run" / "results.sqlite", "SELECT trajectory FROM trials");
  ASSERT_EQ(files.size(), 1u);
  const auto sets = AllDatasets(d / "run" / files[0][0]);
  for (const char* name : {"gait/designed", "gait/learned", "gait/reward_learned", "gait/gains", "hk/controller/C", "x",
                           "y", "episode", "snapshot_episode"})
    ASSERT_TRUE(sets.count(name)) << name;
  const auto &designed = sets.at("gait/designed"), &learned = sets.at("gait/learned"),
             &rewarded = sets.at("gait/reward_learned"), &gains = sets.at("gait/gains");
  ASSERT_EQ(sets.at("snapshot_episode").size(), 6u);  // the end of each episode (record_every = 1)
  // The world's state with every row: the pose (7 columns) and the velocity (4), whose forward
  // part the reward is made of.
  ASSERT_TRUE(sets.count("pose") && sets.count("world/velocity"));
  EXPECT_EQ(sets.at("pose").size(), 7 * sets.at("episode").size());
  EXPECT_EQ(sets.at("world/velocity").size(), 4 * sets.at("episode").size());
  EXPECT_GT(sets.at("pose")[2], 0.2);  // the trunk's height at the first row
  ASSERT_EQ(designed.size(), 6u * 144);
  ASSERT_EQ(gains.size(), 6u * 3);
  const Eigen::MatrixXd wd = homeo::learners::DesignedTripodMatrix(1.0, 2.0);
  for (std::size_t k = 0; k < 6; ++k) EXPECT_LT((Snapshot(designed, k) - wd).norm(), 1e-15) << k;
  // The designed gain sets ρ to 10 (ρ(W_D) = 1); g_B is set when the learned phase starts, g_C when
  // the reward-learned one does.
  EXPECT_DOUBLE_EQ(gains[0], 10.0);
  EXPECT_TRUE(std::isnan(gains[1]) && std::isnan(gains[2]));
  EXPECT_FALSE(std::isnan(gains[3 + 1]));
  EXPECT_TRUE(std::isnan(gains[4 * 3 + 2]));
  EXPECT_FALSE(std::isnan(gains[5 * 3 + 2]));
  // W_B: learned in episode 0 and frozen from then on; W̄_C: 0 until the explore phase (episodes
  // 2-4) and frozen after it.
  const Eigen::MatrixXd wb = Snapshot(learned, 0), wc = Snapshot(rewarded, 4);
  EXPECT_GT(wb.norm(), 0.5);
  for (std::size_t k = 1; k < 6; ++k) EXPECT_EQ(Snapshot(learned, k), wb) << k;
  // W̄_C stays exactly 0 until the explore phase has seen a positive reward (gait_matrix.h), which
  // depends on the seed's first explore episode; by the phase's end it has, and learned.
  EXPECT_EQ(Snapshot(rewarded, 1).norm(), 0.0);
  EXPECT_GT(wc.norm(), 0.0);
  EXPECT_TRUE(Snapshot(rewarded, 3) != Snapshot(rewarded, 2) || Snapshot(rewarded, 4) != Snapshot(rewarded, 3));
  EXPECT_EQ(Snapshot(rewarded, 5), wc);
  // W_B learned from the designed loop keeps its rotation: its leading eigenvalues are a complex
  // pair, and it is closer to W_D than to its transpose (which has the same eigenvalues but turns
  // the legs the other way): the index order of eq 5.19 on the robot's own data.
  const Eigen::VectorXcd ev = wb.eigenvalues();
  Eigen::Index lead = 0;
  ev.cwiseAbs().maxCoeff(&lead);
  EXPECT_GT(std::abs(ev[lead].imag()), 0.1 * std::abs(ev[lead]));
  const double along = (wb.array() * wd.array()).sum(), against = (wb.array() * wd.transpose().array()).sum();
  EXPECT_GT(along, against + 0.1 * wb.norm() * wd.norm()) << along << " " << against;
  // Each closed loop's command is clip(g·W·x) of the same row's sensors.
  const auto &x = sets.at("x"), &y = sets.at("y"), &ep = sets.at("episode");
  const Eigen::MatrixXd* mats[6] = {&wd, &wb, nullptr, nullptr, nullptr, &wc};
  const double g[6] = {gains[0], gains[3 + 1], 0, 0, 0, gains[5 * 3 + 2]};
  std::size_t checked = 0;
  for (std::size_t k = 0; k < ep.size(); ++k) {
    const auto e = static_cast<std::size_t>(ep[k]);
    if (!mats[e]) continue;
    const auto xr = RowOf(x, 12, k), yr = RowOf(y, 12, k);
    const Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(xr.data(), 12);
    Eigen::VectorXd expect;
    homeo::learners::ClosedLoop(*mats[e], g[e], xv, expect);
    for (int j = 0; j < 12; ++j) ASSERT_DOUBLE_EQ(yr[static_cast<std::size_t>(j)], expect[j]) << "row " << k;
    ++checked;
  }
  EXPECT_EQ(checked, 3u * 200);
  // The explore phase is homeokinesis: its C changes during episodes 2-4 only.
  const auto& c = sets.at("hk/controller/C");
  ASSERT_EQ(c.size(), 6u * 144);
  EXPECT_EQ(Snapshot(c, 0), Snapshot(c, 1));
  EXPECT_NE(Snapshot(c, 1), Snapshot(c, 4));
  EXPECT_EQ(Snapshot(c, 4), Snapshot(c, 5));
  // The report draws the three matrices as heat maps (rows motors) and the reward over time, each
  // from the data it wrote: the learned matrix's file is W_B row by row.
  const auto rep = Homeo("report " + (d / "run").string());
  ASSERT_EQ(rep.code, 0) << rep.output;
  const fs::path plots = d / "run" / "report" / "plots";
  const std::string md = ReadAll(d / "run" / "report" / "report.md");
  EXPECT_NE(md.find("Gait matrices and reward over time"), std::string::npos) << md;
  for (const char* part : {"designed", "learned", "reward_learned", "reward", "leg-path", "leg-time"})
    EXPECT_TRUE(fs::exists(plots / ("02-gait-" + std::string(part) + ".svg"))) << part;
  // The learning curves' reward over simulated time: episode k ends at (k + 1)·4 s, and its mean
  // reward is its return over its 4 s.
  EXPECT_TRUE(fs::exists(plots / "01-learning-minutes.svg"));
  const Rows returns = Sql(d / "run" / "results.sqlite", "SELECT return FROM episodes ORDER BY episode");
  ASSERT_EQ(returns.size(), 6u);
  std::istringstream curve(ReadAll(plots / "01-learning.dat"));
  std::string line;
  int seen = 0;
  while (std::getline(curve, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream cols(line);
    double c[9];
    for (double& v : c) ASSERT_TRUE(cols >> v) << line;
    const auto k = static_cast<std::size_t>(c[0]);
    EXPECT_NEAR(c[6], (c[0] + 1) * 4.0 / 60.0, 1e-12) << line;
    EXPECT_NEAR(c[7], std::stod(returns[k][0]) / 4.0, 1e-9) << line;
    ++seen;
  }
  EXPECT_EQ(seen, 6);
  std::istringstream dat(ReadAll(plots / "02-gait-learned.dat"));
  Eigen::MatrixXd read(12, 12);
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) ASSERT_TRUE(dat >> read(i, j));
  EXPECT_LT((read - wb).norm(), 1e-12);
}

// The options tried against latching (docs/gait-matrix.md "Keeping the loops walking"): a closed
// loop whose command stopped changing for restart_after is restarted (random targets in ±0.5
// held for 0.5 s, counted per phase); the learned matrices' gains set rho_learned; the guided
// reward phase keeps homeokinesis driving and learning, its command biased by g_C·W̄_C·x.
TEST(GaitMatrixRun, LatchedLoopsRestartAndTheGuidedPhaseKeepsHomeokinesisDriving) {
  const fs::path d = TempDir("gait-restart");
  Write(d / "s.toml", std::string(kHeader) +
                          "restart_after = 0.1\nrho_learned = 3.0\nlearn_while_moving = true\n"
                          "reward_phase = \"guided\"\n"
                          "[task]\nkind = \"walk\"\nepisodes = 6\nepisode_time = 4.0\nstart_range = 0.5\n");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto files = Sql(d / "run" / "results.sqlite", "SELECT trajectory FROM trials");
  ASSERT_EQ(files.size(), 1u);
  const auto sets = AllDatasets(d / "run" / files[0][0]);
  ASSERT_TRUE(sets.count("gait/restarts"));
  const auto &restarts = sets.at("gait/restarts"), &gains = sets.at("gait/gains");
  ASSERT_EQ(restarts.size(), 6u * 4);
  // Counts per phase, over the run: never in the explore phase (homeokinesis is not restarted).
  for (std::size_t k = 1; k < 6; ++k)
    for (std::size_t p = 0; p < 4; ++p) EXPECT_GE(restarts[k * 4 + p], restarts[(k - 1) * 4 + p]);
  EXPECT_EQ(restarts[5 * 4 + 2], 0.0);
  const double total = restarts[5 * 4 + 0] + restarts[5 * 4 + 1] + restarts[5 * 4 + 3];
  EXPECT_GT(total, 0.0);
  // The learned matrices' gains give them spectral radius 3; the designed one keeps rho = 10.
  EXPECT_DOUBLE_EQ(gains[0], 10.0);
  const Eigen::MatrixXd wb = Snapshot(sets.at("gait/learned"), 1), wc = Snapshot(sets.at("gait/reward_learned"), 5);
  EXPECT_NEAR(gains[3 + 1] * wb.eigenvalues().cwiseAbs().maxCoeff(), 3.0, 1e-9);
  EXPECT_NEAR(gains[5 * 3 + 2] * wc.eigenvalues().cwiseAbs().maxCoeff(), 3.0, 1e-9);
  // Every restart holds one command within ±0.5 for 25 RL steps (0.5 s): in the closed-loop phases,
  // runs of 25 equal rows inside ±0.5 are as many as the restarts (a latched loop sits at the limits).
  const auto &y = sets.at("y"), &ep = sets.at("episode");
  int held = 0;
  for (std::size_t k = 0; k + 25 <= ep.size();) {
    const auto row = RowOf(y, 12, k);
    bool inside = std::all_of(row.begin(), row.end(), [](double v) { return std::abs(v) <= 0.5; });
    std::size_t n = 1;
    while (k + n < ep.size() && ep[k + n] == ep[k] && RowOf(y, 12, k + n) == row) ++n;
    if (inside && n >= 25 && ep[k] != 2 && ep[k] != 3 && ep[k] != 4) {
      held += static_cast<int>(n / 25);
      EXPECT_EQ(n % 25, 0u) << "row " << k;
    }
    k += n;
  }
  EXPECT_EQ(held, static_cast<int>(total));
  // The guided phase: homeokinesis learns on (its C changes in episode 5) and the command is not
  // the plain closed loop's.
  const auto& c = sets.at("hk/controller/C");
  EXPECT_NE(Snapshot(c, 4), Snapshot(c, 5));
  const auto& x = sets.at("x");
  int differ = 0, rows5 = 0;
  for (std::size_t k = 0; k < ep.size(); ++k) {
    if (ep[k] != 5) continue;
    ++rows5;
    const auto xr = RowOf(x, 12, k), yr = RowOf(y, 12, k);
    Eigen::VectorXd plain;
    homeo::learners::ClosedLoop(wc, gains[5 * 3 + 2], Eigen::Map<const Eigen::VectorXd>(xr.data(), 12), plain);
    if ((Eigen::Map<const Eigen::VectorXd>(yr.data(), 12) - plain).cwiseAbs().maxCoeff() > 1e-9) ++differ;
  }
  EXPECT_EQ(rows5, 200);
  EXPECT_GT(differ, rows5 / 2);
}

TEST(GaitMatrixRun, ScheduleAndRobotThatDoNotFitAreRefusedAtSpecTime) {
  const fs::path d = TempDir("gait-bad");
  Write(d / "a.toml", std::string(kHeader) + "[task]\nkind = \"walk\"\nepisodes = 5\n");
  auto r = Homeo("run " + (d / "a.toml").string() + " --out " + (d / "a").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("controller.designed_episodes: expected the four phases' episodes"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("task.episodes = 5, found 6"), std::string::npos) << r.output;
  std::string rates = std::string(kHeader) + "[task]\nkind = \"walk\"\n";
  rates.replace(rates.find("kind = \"hexapod\""), 16, "kind = \"hexapod\"\nsense_rates = true");
  Write(d / "b.toml", rates);
  r = Homeo("run " + (d / "b.toml").string() + " --out " + (d / "b").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("controller.kind: expected an agent of 12 joint-angle sensors"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("found 24 sensors"), std::string::npos) << r.output;
  // The signed forward reward needs a robot that records its forward speed.
  Write(d / "c.toml",
        "[study]\nname = \"c\"\n[robot]\nkind = \"wentelteefje\"\n[controller]\nkind = \"actor_critic\"\n"
        "[task]\nkind = \"walk\"\n");
  r = Homeo("run " + (d / "c.toml").string() + " --out " + (d / "c").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("c.toml:8:8: task.reward: expected \"com_speed\""), std::string::npos) << r.output;
  // virtual_leg on a wentelteefje with rotating legs.
  Write(d / "e.toml",
        "[study]\nname = \"e\"\n[robot]\nkind = \"wentelteefje\"\nlegs = \"rotating\"\n[controller]\n"
        "kind = \"actor_critic\"\n[task]\nkind = \"virtual_leg\"\n");
  r = Homeo("run " + (d / "e.toml").string() + " --out " + (d / "e").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("task.kind: task.kind = \"virtual_leg\" needs six two-axis servo legs"), std::string::npos)
      << r.output;
}

TEST(GaitMatrixRun, RunsAreBitIdenticalAcrossThreads) {
  const fs::path d = TempDir("gait-threads");
  std::string spec = std::string(kHeader) +
                     "designed_episodes = 1\nlearned_episodes = 0\nexplore_episodes = 1\n"
                     "reward_learned_episodes = 1\n[task]\nkind = \"walk\"\nepisodes = 3\nepisode_time = 2.0\n"
                     "start_range = 0.5\n";
  spec.replace(spec.find("seed = 5"), 8, "seed = 5\nrepetitions = 2");
  Write(d / "s.toml", spec);
  const auto [ea, eb] = EpisodesOnOneAndTwoThreads(d / "s.toml", d);
  ASSERT_EQ(ea.size(), 6u);
  EXPECT_EQ(ea, eb);
  const auto files = Sql(d / "one" / "results.sqlite", "SELECT trajectory FROM trials ORDER BY key");
  const auto files2 = Sql(d / "two" / "results.sqlite", "SELECT trajectory FROM trials ORDER BY key");
  ASSERT_EQ(files.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto s1 = AllDatasets(d / "one" / files[i][0]), s2 = AllDatasets(d / "two" / files2[i][0]);
    for (const char* name : {"y", "gait/reward_learned", "gait/gains", "rl/reward"}) {
      ASSERT_TRUE(s1.count(name)) << name;
      EXPECT_EQ(s1.at(name).size(), s2.at(name).size()) << name;
      EXPECT_TRUE(std::equal(s1.at(name).begin(), s1.at(name).end(), s2.at(name).begin(), [](double u, double v) {
        return u == v || (std::isnan(u) && std::isnan(v));
      })) << name;
    }
  }
}
