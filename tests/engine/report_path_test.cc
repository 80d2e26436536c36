// The report's trajectory plots: a periodic x (the pendulum's θ, wrapped to ±π) breaks its line
// where it wraps instead of drawing a horizontal line across the whole plot (thesis Fig 3.6).

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "util.h"

using namespace homeo_test;

TEST(ReportPath, APendulumThatTurnsBreaksItsStateSpaceLineAtTheWrap) {
  const fs::path d = TempDir("report_path");
  // No learning, C = 0 (y = 0): the pendulum started at 10 rad/s turns over many times.
  Write(d / "s.toml", R"([study]
name = "spin"
seed = 1
duration = 20.0
warmup = 0.0
[robot]
kind = "pendulum"
omega0 = 10.0
[controller]
kind = "homeokinetic"
eps_c = 0.0
c_init = 0.0
[model]
kind = "linear"
eps_a = 0.0
)");
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string()).code, 0);
  EXPECT_GE(std::stod(Sql(d / "run" / "results.sqlite", "SELECT full_turns FROM results")[0][0]), 3.0);
  const auto r = Homeo("report " + (d / "run").string() + " --out " + (d / "rep").string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::string dat;
  for (const auto& e : fs::directory_iterator(d / "rep" / "plots"))
    if (e.path().extension() == ".dat" && e.path().filename().string().find("path-world-omega") != std::string::npos)
      dat = ReadAll(e.path());
  ASSERT_FALSE(dat.empty()) << "no state-space plot data";
  std::istringstream in(dat);
  std::string line;
  bool have_prev = false;
  double prev = 0;
  int rows = 0, breaks = 0;
  while (std::getline(in, line)) {
    if (line.empty()) {
      if (have_prev) ++breaks;
      have_prev = false;
      continue;
    }
    if (line[0] == '#') continue;
    const double theta = std::stod(line.substr(0, line.find('\t')));
    if (have_prev) {
      EXPECT_LT(std::abs(theta - prev), 3.14159) << "a line across the plot at row " << rows;
    }
    prev = theta;
    have_prev = true;
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_GE(breaks, 3) << "a break at each wrap";
}
