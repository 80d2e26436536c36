// The corpus tests/specs/bad/: every malformed spec exits 2 with its exact message (file:line:
// column, key path, expected, found) and creates nothing. Messages are in expected.tsv.

#include <gtest/gtest.h>

#include <set>

#include "util.h"

using namespace homeo_test;

namespace {
const fs::path kCorpus = fs::path(HOMEO_SOURCE_DIR) / "tests/specs/bad";

std::map<std::string, std::string> Expected() {
  std::map<std::string, std::string> out;
  std::ifstream in(kCorpus / "expected.tsv");
  std::string line;
  while (std::getline(in, line)) {
    const auto tab = line.find('\t');
    if (tab != std::string::npos) out[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return out;
}
}  // namespace

TEST(BadSpecs, EveryCorpusSpecExitsTwoWithItsMessageAndCreatesNothing) {
  const auto expected = Expected();
  std::set<std::string> seen;
  for (const auto& e : fs::directory_iterator(kCorpus)) {
    if (e.path().extension() != ".toml") continue;
    const std::string name = e.path().filename();
    seen.insert(name);
    ASSERT_TRUE(expected.count(name)) << name << " has no line in expected.tsv";
    for (const char* cmd : {"run", "plan"}) {
      const fs::path wd = TempDir("badspec");
      const auto r = Homeo(std::string(cmd) + " " + e.path().string(), wd);
      EXPECT_EQ(r.code, 2) << name << ": " << r.output;
      EXPECT_EQ(r.output, "error: " + e.path().string() + expected.at(name) + "\n") << name;
      EXPECT_TRUE(fs::is_empty(wd)) << cmd << " " << name << " created something";
      fs::remove_all(wd);
    }
  }
  EXPECT_GE(seen.size(), 25u);
  for (const auto& [name, msg] : expected) EXPECT_TRUE(seen.count(name)) << "expected.tsv names a missing " << name;
}

TEST(BadSpecs, UnreadableSpecFiles) {
  const fs::path wd = TempDir("unreadable");
  auto r = Homeo("run missing.toml", wd);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output, "error: missing.toml:1:1: cannot read the spec file (No such file or directory)\n");
  fs::create_directories(wd / "adir.toml");
  r = Homeo("run adir.toml", wd);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output, "error: adir.toml:1:1: cannot read the spec file (Is a directory)\n");
  fs::remove(wd / "adir.toml");
  EXPECT_TRUE(fs::is_empty(wd));
}

TEST(BadSpecs, LargeGridRunsWhenTheLimitIsRaised) {
  const auto r = Homeo("plan " + (kCorpus / "23-grid-too-large.toml").string() + " --max-trials 200000 --rows 1");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("120000 trials"), std::string::npos) << r.output;
}

TEST(BadSpecs, ResumeOfADirectoryWithoutAStudy) {
  const fs::path wd = TempDir("resume-bad");
  auto r = Homeo("resume " + wd.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output, "error: " + wd.string() + " is not a homeo run directory (no results.sqlite)\n");
  r = Homeo("resume");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("error: missing argument DIR"), std::string::npos) << r.output;
  r = Homeo("run x.toml --threads -1", wd);
  EXPECT_EQ(r.code, 2);
  r = Homeo("run x.toml --threads many", wd);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("error: the argument ('many') for option '--threads' is invalid"), std::string::npos)
      << r.output;
}
