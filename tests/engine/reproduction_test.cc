// The committed reproduction archive (docs/reproduction.md "The archive"): the committed page is
// what `homeo reproduction` gives from it, every entry ran the spec that ships today, and a sample
// of its trials gives every archived value again, bit for bit (`homeo verify`).

#include <gtest/gtest.h>

#include <sqlite3.h>

#include <fstream>
#include <iostream>
#include <set>

#include "homeo/spec/spec.h"
#include "util.h"

using namespace homeo_test;

namespace {

std::string SpecOf(const fs::path& entry) {
  std::ifstream in(entry / "archive.toml");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("spec = \"", 0) == 0) return line.substr(8, line.size() - 9);
  return "";
}

/// The archive's entries: every study and every staged shard (staging/<study>/<shard>).
std::vector<fs::path> Entries() {
  const fs::path root = fs::path(HOMEO_SOURCE_DIR) / "data/reproduction";
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(root))
    if (fs::exists(e.path() / "archive.toml")) out.push_back(e.path());
  if (fs::is_directory(root / "staging"))
    for (const auto& study : fs::directory_iterator(root / "staging"))
      for (const auto& e : fs::directory_iterator(study.path()))
        if (fs::exists(e.path() / "archive.toml")) out.push_back(e.path());
  return out;
}

}  // namespace

// The committed reproduction page is what the committed archive gives, and every archived study
// ran the spec that ships with homeo today (a changed spec must be run and archived again).
TEST(Reproduction, CommittedPageIsWhatTheArchiveGives) {
  const auto r = Homeo("reproduction data/reproduction --check docs/reproduction-status.md", HOMEO_SOURCE_DIR);
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST(Reproduction, EveryArchivedStudyRanTheShippedSpec) {
  int entries = 0;
  for (const auto& e : Entries()) {
    ++entries;
    const std::string spec = SpecOf(e);
    ASSERT_FALSE(spec.empty()) << e;
    ASSERT_TRUE(fs::exists(fs::path(HOMEO_SOURCE_DIR) / spec)) << spec;
    EXPECT_EQ(ReadAll(fs::path(HOMEO_SOURCE_DIR) / spec), ReadAll(e / "study.toml"))
        << spec << " is not the spec archived in " << e << ": run it and archive it again (docs/reproduction.md)";
  }
  EXPECT_GT(entries, 0);
}

// Every archived trial is a trial of its spec's plan with this homeo, and a whole entry holds the
// plan exactly: a changed default that re-keyed trials whose behaviour it did not change (or a
// model-version change) fails here, study by study, before any trial is re-run.
TEST(Reproduction, EveryArchivedTrialKeepsItsKey) {
  for (const auto& e : Entries()) {
    std::set<std::string> planned, archived;
    for (const auto& t : homeo::engine::Expand(homeo::engine::ParseSpecFile((e / "study.toml").string()),
                                               std::numeric_limits<std::int64_t>::max()))
      planned.insert(t.key);
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2((e / "results.sqlite").string().c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK)
        << e;
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT key FROM trials WHERE active = 1", -1, &st, nullptr), SQLITE_OK) << e;
    while (sqlite3_step(st) == SQLITE_ROW) archived.insert(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
    sqlite3_finalize(st);
    sqlite3_close(db);
    ASSERT_FALSE(archived.empty()) << e;
    for (const auto& k : archived) {
      EXPECT_TRUE(planned.count(k)) << e << ": trial " << k << " is not in the plan";
    }
    if (e.parent_path().parent_path().filename() != "staging") {
      EXPECT_EQ(archived.size(), planned.size()) << e << " does not hold its whole plan";
    }
  }
}

// A science regression test on a sample of the archive: this homeo gives every archived value
// again, bit for bit (two trials of every study and staged shard, those estimated under 15
// core-seconds).
TEST(Reproduction, ASampleOfTheArchiveVerifiesBitForBit) {
  for (const auto& e : Entries()) {
    const auto v = Homeo("verify " + e.string() + " --sample 2 --max-seconds 15 -q");
    EXPECT_EQ(v.code, 0) << v.output;
    std::cout << v.output;
  }
}
