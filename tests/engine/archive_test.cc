// The reproduction archive (docs/reproduction.md "The archive"): `homeo archive` keeps a finished
// run without trajectories; check, report and verify work on the entry; runs do not write into it;
// verify finds a changed value; `homeo reproduction` writes the page and finds a stale one.

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>

#include "util.h"

using namespace homeo_test;

namespace {

const char* kStudy = R"([study]
name = "archived"
seed = 4
repetitions = 3
duration = 4.0
[robot]
kind = "toy1d"
[sweep.grid]
"controller.eps_c" = [0.05, 0.2]

[[claim]]
name = "some-error"
source = "Fig 0"
statement = "the prediction error is positive"
query = "SELECT \"controller.eps_c\", pred_error FROM results"
relation = "range"
min = 0.0

[[table]]
name = "by-eps"
title = "Error by learning rate"
query = "SELECT \"controller.eps_c\" AS eps_c, count(*) AS n FROM results GROUP BY 1 ORDER BY 1"
note = "two points, three repetitions each"
)";

void Exec(const fs::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
}

}  // namespace

TEST(Archive, AnArchivedStudyIsCheckedReportedAndVerifiedButNotRunInto) {
  const fs::path d = TempDir("archive");
  Write(d / "s.toml", kStudy);
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string() + " -q").code, 0);
  // Another spec than the run's, and a run with a pending trial, are refused.
  Write(d / "other.toml", std::string(kStudy) + "\n# edited\n");
  const auto other =
      Homeo("archive " + (d / "run").string() + " " + (d / "a").string() + " --spec " + (d / "other.toml").string());
  EXPECT_EQ(other.code, 2) << other.output;
  EXPECT_NE(other.output.find("ran another spec"), std::string::npos) << other.output;
  fs::copy(d / "run", d / "pending", fs::copy_options::recursive);
  Exec(d / "pending" / "results.sqlite",
       "UPDATE trials SET status = 'pending' WHERE key = (SELECT min(key) FROM trials)");
  const auto pending =
      Homeo("archive " + (d / "pending").string() + " " + (d / "a").string() + " --spec " + (d / "s.toml").string());
  EXPECT_EQ(pending.code, 2) << pending.output;
  EXPECT_NE(pending.output.find("1 trials pending"), std::string::npos) << pending.output;
  EXPECT_FALSE(fs::exists(d / "a"));

  const auto a = Homeo("archive " + (d / "run").string() + " " + (d / "a").string() + " --spec " +
                       (d / "s.toml").string() + " --command 'homeo run s.toml' --machine 'test machine'");
  ASSERT_EQ(a.code, 0) << a.output;
  EXPECT_TRUE(fs::exists(d / "a" / "results.sqlite"));
  EXPECT_TRUE(fs::exists(d / "a" / "study.toml"));
  EXPECT_FALSE(fs::exists(d / "a" / "trajectories"));
  EXPECT_EQ(ReadAll(d / "a" / "study.toml"), kStudy);
  const std::string info = ReadAll(d / "a" / "archive.toml");
  for (const char* want :
       {"study = \"archived\"", "key_version = 2", "trials = 6", "done = 6", "command = \"homeo run s.toml\"",
        "machine = \"test machine\"", "model_version = \"homeo-model"})
    EXPECT_NE(info.find(want), std::string::npos) << want << "\n" << info;
  EXPECT_EQ(Sql(d / "a" / "results.sqlite", "PRAGMA journal_mode"), (Rows{{"delete"}}));

  // check gives what it gives on the run; the report draws what needs no trajectory.
  const auto c_run = Homeo("check " + (d / "run").string()), c_arc = Homeo("check " + (d / "a").string());
  EXPECT_EQ(c_arc.code, 0) << c_arc.output;
  EXPECT_EQ(c_arc.output, c_run.output);
  const auto rep = Homeo("report " + (d / "a").string() + " --out " + (d / "rep").string() + " -q");
  EXPECT_EQ(rep.code, 0) << rep.output;
  EXPECT_NE(ReadAll(d / "rep" / "report.md").find("an archived study keeps none"), std::string::npos);

  // Runs do not write into an archive entry (they would redo every trial without its trajectory).
  const auto into = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "a").string());
  EXPECT_EQ(into.code, 2) << into.output;
  EXPECT_NE(into.output.find("is an archived study"), std::string::npos) << into.output;

  // verify: the same, bit for bit; a changed metric or episode is found and named.
  const auto v = Homeo("verify " + (d / "a").string() + " --sample 4");
  EXPECT_EQ(v.code, 0) << v.output;
  EXPECT_NE(v.output.find("4 of 6 ended trials re-run: 4 the same, 0 differ"), std::string::npos) << v.output;
  const auto all = Homeo("verify " + (d / "run").string() + " -q");
  EXPECT_EQ(all.code, 0) << all.output;
  EXPECT_NE(all.output.find("6 of 6 ended trials re-run: 6 the same"), std::string::npos) << all.output;
  fs::copy(d / "a", d / "changed", fs::copy_options::recursive);
  Exec(d / "changed" / "results.sqlite",
       "UPDATE metrics SET value = value * (1 + 1e-15) WHERE name = 'pred_error' AND trial_key = (SELECT min(key) FROM "
       "trials)");
  const auto changed = Homeo("verify " + (d / "changed").string() + " -q");
  EXPECT_EQ(changed.code, 3) << changed.output;
  EXPECT_NE(changed.output.find("metric pred_error: stored"), std::string::npos) << changed.output;
  EXPECT_NE(changed.output.find("5 the same, 1 differ"), std::string::npos) << changed.output;
  const auto skipped = Homeo("verify " + (d / "a").string() + " --max-seconds 1e-9 -q");
  EXPECT_EQ(skipped.code, 0) << skipped.output;
  EXPECT_NE(skipped.output.find("0 the same, 0 differ, 6 left out"), std::string::npos) << skipped.output;

  // The page of an archive of one entry: its claim in the status table, provenance, its table.
  fs::create_directories(d / "root");
  fs::rename(d / "a", d / "root" / "archived");
  const auto page = Homeo("reproduction root", d);
  ASSERT_EQ(page.code, 0) << page.output;
  for (const char* want : {"| archived | some-error | Fig 0 |", "## archived", "### Error by learning rate",
                           "| eps\\_c | n |", "| 0.05 | 3 |", "two points, three repetitions each",
                           "produced with `homeo run s.toml` on test machine", "1 study, 1 claims, 1 pass"})
    EXPECT_NE(page.output.find(want), std::string::npos) << want << "\n" << page.output;
  Write(d / "page.md", page.output);
  EXPECT_EQ(Homeo("reproduction root --check page.md", d).code, 0);
  Write(d / "page.md", page.output + "stale\n");
  const auto stale = Homeo("reproduction root --check page.md", d);
  EXPECT_EQ(stale.code, 3) << stale.output;
  EXPECT_NE(stale.output.find("homeo reproduction root --format md > page.md"), std::string::npos) << stale.output;
}
