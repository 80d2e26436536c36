// The quick variants of the reproduction, reference and RL studies (studies/reproduce/quick,
// studies/reference/quick, studies/rl-doya-pendulum-quick.toml): each runs to the end without a failed trial, and
// `homeo check` on it evaluates every claim it declares, each PASS or FAIL or MISSING (exit 0 or 3), none an ERROR.
// Whether the claims hold is a question for the full studies (docs/reproduction.md).

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "util.h"

using namespace homeo_test;

namespace {

int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

}  // namespace

TEST(Reproduce, EveryQuickStudyRunsAndEveryClaimIsEvaluated) {
  int studies = 0;
  std::vector<fs::path> specs;
  for (const char* dir : {"studies/reproduce/quick", "studies/reference/quick"})
    for (const auto& e : fs::directory_iterator(fs::path(HOMEO_SOURCE_DIR) / dir))
      if (e.path().extension() == ".toml") specs.push_back(e.path());
  specs.push_back(fs::path(HOMEO_SOURCE_DIR) / "studies/rl-doya-pendulum-quick.toml");  // the RL studies' quick one
  for (const auto& path : specs) {
    SCOPED_TRACE(path.string());
    ++studies;
    const std::string spec = ReadAll(path);
    const int claims = CountOf(spec, "[[claim]]");
    EXPECT_GE(claims, 1) << "a reproduction study states what it reproduces";
    const fs::path run = TempDir("reproduce_" + path.stem().string());
    const auto r = Homeo("run " + path.string() + " --out " + (run / "run").string());
    ASSERT_EQ(r.code, 0) << r.output;
    const auto c = Homeo("check " + (run / "run").string() + " --format json");
    EXPECT_TRUE(c.code == 0 || c.code == 3) << c.output;
    EXPECT_EQ(CountOf(c.output, "\"result\": "), claims) << c.output;
    EXPECT_EQ(CountOf(c.output, "\"result\": \"ERROR\""), 0) << c.output;
  }
  EXPECT_GE(studies, 6);
}
