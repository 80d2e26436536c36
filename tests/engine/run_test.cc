// End-to-end: the homeo binary on small studies; results read back with the SQLite and HDF5 C
// APIs directly (no homeo code on the reading side).

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <thread>

#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"
#include "util.h"

using namespace homeo_test;

namespace {

const char* kSmall = R"([study]
name = "small"
seed = 3
repetitions = 2
duration = 20.0
warmup = 2.0
snapshot_every = 50
[sweep.grid]
"controller.eps_c" = [0.05, 0.1]
[[sweep.variants]]
set = { "robot.kind" = "toy1d" }
[[sweep.variants]]
set = { "robot.kind" = "pendulum", "controller.c_init" = 0.1 }
)";

}  // namespace

TEST(EndToEnd, SameStudyOnOneAndTwoThreadsIsBitIdentical) {
  const fs::path d = TempDir("threads");
  Write(d / "s.toml",
        std::string(kSmall) +
            "[[sweep.variants]]\nset = { \"robot.kind\" = \"rover\", \"robot.terrain.difficulty\" = 0.5 }\n"
            "[[sweep.variants]]\nset = { \"robot.kind\" = \"sphere\" }\n"
            "[[sweep.variants]]\nset = { \"robot.kind\" = \"hexapod\", \"robot.terrain.difficulty\" = 0.5 }\n");
  const auto r1 = Homeo("run " + (d / "s.toml").string() + " --threads 1 --out " + (d / "one").string());
  ASSERT_EQ(r1.code, 0) << r1.output;
  const auto r2 = Homeo("run " + (d / "s.toml").string() + " --threads 2 --out " + (d / "two").string());
  ASSERT_EQ(r2.code, 0) << r2.output;
  const std::string q =
      "SELECT t.key, t.status, m.name, m.value FROM trials t JOIN metrics m ON m.trial_key = t.key "
      "ORDER BY t.key, m.name";
  const Rows a = Sql(d / "one" / "results.sqlite", q), b = Sql(d / "two" / "results.sqlite", q);
  // metrics: the 5 every trial has, and toy1d 1, pendulum 5, rover 4, sphere 7, hexapod 7 of its own
  ASSERT_EQ(a.size(), 4u * 5u * 5u + 4u * 1u + 4u * 5u + 4u * 4u + 4u * 7u + 4u * 7u);
  EXPECT_EQ(a, b);
  int files = 0;
  for (const auto& e : fs::directory_iterator(d / "one" / "trajectories")) {
    const auto other = d / "two" / "trajectories" / e.path().filename();
    ASSERT_TRUE(fs::exists(other)) << other;
    const auto da = AllDatasets(e.path()), db = AllDatasets(other);
    EXPECT_GE(da.size(), 9u);
    ASSERT_EQ(da.size(), db.size());
    for (const auto& [name, values] : da) {
      ASSERT_EQ(values.size(), db.at(name).size()) << name;
      EXPECT_EQ(0, std::memcmp(values.data(), db.at(name).data(), values.size() * sizeof(double)))
          << e.path() << " " << name;
    }
    ++files;
  }
  EXPECT_EQ(files, 20);
}

TEST(EndToEnd, QuickStartRunsAndIsReadableWithoutHomeo) {
  const fs::path d = TempDir("quickstart");
  const auto r =
      Homeo("run " + std::string(HOMEO_SOURCE_DIR) + "/studies/quickstart.toml --out " + (d / "qs").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("results: " + (d / "qs" / "results.sqlite").string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("example query:"), std::string::npos);
  // The results view: one row per trial, one column per parameter path and metric.
  const Rows rows = Sql(d / "qs" / "results.sqlite",
                        "SELECT key, status, \"robot.kind\", \"controller.eps_c\", \"model.eps_a\", pred_error, "
                        "sign_changes, full_turns, state_coverage FROM results");
  ASSERT_EQ(rows.size(), 36u);
  int toy = 0, pendulum = 0;
  for (const auto& row : rows) {
    EXPECT_EQ(row[1], "done");
    EXPECT_NE(row[5], "NULL");
    if (row[2] == "toy1d") {
      ++toy;
      EXPECT_NE(row[6], "NULL");
      EXPECT_EQ(row[7], "NULL");
    } else {
      ++pendulum;
      EXPECT_EQ(row[6], "NULL");
      EXPECT_NE(row[8], "NULL");
    }
  }
  EXPECT_EQ(toy, 18);
  EXPECT_EQ(pendulum, 18);
  // One trajectory through the HDF5 C API.
  const std::string key = rows.front()[0];
  const fs::path h5 = d / "qs" / "trajectories" / (key + ".h5");
  ASSERT_TRUE(fs::exists(h5));
  EXPECT_EQ(StringAttr(h5, "key"), key);
  EXPECT_NE(StringAttr(h5, "parameters").find("\"controller.eps_c\": 0.01"), std::string::npos);
  const auto ds = AllDatasets(h5);
  ASSERT_EQ(ds.at("t").size(), 18000u);
  EXPECT_EQ(ds.at("t")[1], 0.01);
  EXPECT_EQ(ds.at("x").size(), 18000u);
  EXPECT_EQ(ds.at("controller/C").size(), 180u);
  EXPECT_TRUE(ds.count("model/A") && ds.count("model/b") && ds.count("controller/h") && ds.count("xhat"));
  EXPECT_TRUE(std::isnan(ds.at("xhat")[0]));  // no prediction before the first step
  // No temporary files left.
  for (const auto& e : fs::recursive_directory_iterator(d / "qs")) EXPECT_NE(e.path().extension(), ".tmp") << e.path();

  // Running again does nothing and changes nothing.
  const Rows before = Sql(d / "qs" / "results.sqlite", "SELECT key, pred_error FROM results");
  const auto again =
      Homeo("run " + std::string(HOMEO_SOURCE_DIR) + "/studies/quickstart.toml --out " + (d / "qs").string());
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("36 already finished, 0 to run"), std::string::npos) << again.output;
  EXPECT_EQ(before, Sql(d / "qs" / "results.sqlite", "SELECT key, pred_error FROM results"));
}

TEST(EndToEnd, ResumeRunsOnlyWhatIsMissing) {
  const fs::path d = TempDir("resume");
  Write(d / "s.toml", kSmall);
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "r").string()).code, 0);
  const Rows before = Sql(d / "r" / "results.sqlite", "SELECT key, pred_error FROM results");
  // Lose one trajectory file, truncate another, leave a stray temporary file: all are repaired.
  const fs::path lost = d / "r" / "trajectories" / (before[3][0] + ".h5");
  const fs::path cut = d / "r" / "trajectories" / (before[5][0] + ".h5");
  fs::remove(lost);
  fs::resize_file(cut, fs::file_size(cut) / 2);
  Write(d / "r" / "trajectories" / "junk.h5.tmp", "x");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "r").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("note: 2 done trial(s) have a missing or unreadable trajectory file; running them again"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("6 already finished, 2 to run"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(lost));
  EXPECT_EQ(AllDatasets(cut).at("t").size(), 2000u);
  EXPECT_FALSE(fs::exists(d / "r" / "trajectories" / "junk.h5.tmp"));
  EXPECT_EQ(before, Sql(d / "r" / "results.sqlite", "SELECT key, pred_error FROM results"));
}

TEST(EndToEnd, FailedTrialsAreRecordedAndGiveExitThree) {
  const fs::path d = TempDir("failed");
  Write(d / "s.toml", R"([study]
name = "f"
duration = 30.0
[robot]
kind = "pendulum"
theta0 = 0.5
max_speed = 2.0
[sweep.grid]
"controller.eps_c" = [0.0, 0.1]
)");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "f").string());
  EXPECT_EQ(r.code, 3) << r.output;
  const Rows rows = Sql(d / "f" / "results.sqlite", "SELECT status, error, error_step, pred_error FROM results");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    EXPECT_EQ(row[0], "failed");
    EXPECT_EQ(row[1], "pendulum angular speed exceeds max_speed");
    EXPECT_GT(std::stoi(row[2]), 0);
    EXPECT_EQ(row[3], "NULL");
  }
  const auto st = Homeo("status " + (d / "f").string());
  EXPECT_EQ(st.code, 0);
  EXPECT_NE(st.output.find("failed: 2"), std::string::npos) << st.output;
  EXPECT_NE(st.output.find("pendulum angular speed exceeds max_speed"), std::string::npos) << st.output;
}

TEST(EndToEnd, BadInputExitsTwoAndCreatesNothing) {
  const fs::path d = TempDir("bad");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[study]\nname = \"b\"\n[robot]\nkind = \"toy1d\"\nalpah = 1.0\n",
       "b.toml:5:1: robot.alpah: unknown parameter (did you mean \"robot.alpha\"?)"},
      {"[study]\nname = \"b\"\n[model]\neps_a = -1.0\n",
       "b.toml:4:9: model.eps_a: expected a value in [0.0, 100.0], found float -1.0"},
      {"[study]\nname = \"b\"\nduration = 5.0\nwarmup = 6.0\n",
       "b.toml:4:10: study.warmup: expected a warm-up shorter than study.duration = 5.0, found 6.0"},
      {"[study]\nname = \"b\"\n[sweep.grid]\n\"controller.eps_c\" = []\n",
       "b.toml:4:22: controller.eps_c: expected a non-empty list of values, found an empty list"},
      {"[study]\nname = \"b\"\n[sweep.grid]\n\"controller.nope\" = [1.0]\n",
       "b.toml:4:1: controller.nope: unknown parameter (did you mean \"controller.noise\"?)"},
      {"[study]\nname = \"b\"\n[robot]\nkind = \"toy1d\"\nalpha = 20.0\n",
       "b.toml:5:9: robot.alpha: expected a value in [-10.0, 10.0], found float 20.0"},
      {"[study]\nname = \"b\"\n[robot]\nkind = \"toy1d\"\nalpha = \"x\"\n",
       "b.toml:5:9: robot.alpha: expected a number, found string \"x\""},
  };
  for (const auto& [text, message] : cases) {
    const fs::path wd = d / "wd";
    fs::remove_all(wd);
    fs::create_directories(wd);
    Write(wd / "b.toml", text);
    // Run from inside wd so the message names the file as given.
    const auto r = Homeo("run b.toml", wd);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_EQ(r.output, "error: " + message + "\n");
    EXPECT_FALSE(fs::exists(wd / "runs")) << "something was created for: " << message;
  }
}

TEST(EndToEnd, BadCommandLines) {
  EXPECT_EQ(Homeo("frobnicate").code, 2);
  const auto u = Homeo("run --bogus x.toml");
  EXPECT_EQ(u.code, 2);
  EXPECT_NE(u.output.find("unrecognised option '--bogus'"), std::string::npos) << u.output;
  const auto s = Homeo("status /nonexistent/dir");
  EXPECT_EQ(s.code, 2);
  EXPECT_EQ(s.output, "error: /nonexistent/dir is not a directory\n");
  const fs::path d = TempDir("notrun");
  const auto n = Homeo("status " + d.string());
  EXPECT_EQ(n.code, 2);
  EXPECT_EQ(n.output, "error: " + d.string() + " is not a homeo run directory (no results.sqlite)\n");
  EXPECT_EQ(Homeo("--help").code, 0);
  EXPECT_EQ(Homeo("run --help").code, 0);
}

TEST(EndToEnd, QueryIsReadOnly) {
  const fs::path d = TempDir("query");
  Write(d / "s.toml", "[study]\nname = \"q\"\nduration = 1.0\n");
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "q").string()).code, 0);
  const auto w = Homeo("query " + (d / "q").string() + " \"DELETE FROM trials\"");
  EXPECT_EQ(w.code, 2);
  EXPECT_EQ(w.output, "error: query: the connection is read-only and this statement would write: DELETE FROM trials\n");
  EXPECT_EQ(Sql(d / "q" / "results.sqlite", "SELECT count(*) FROM trials")[0][0], "1");
  const auto c =
      Homeo("query " + (d / "q").string() + " \"SELECT status, \\\"robot.kind\\\" FROM results\" --format csv");
  EXPECT_EQ(c.code, 0);
  EXPECT_EQ(c.output, "status,robot.kind\ndone,toy1d\n");
}

namespace {

const char* kLong = R"([study]
name = "long"
repetitions = 6
duration = 3000.0
record_every = 5
[robot]
kind = "pendulum"
[sweep.grid]
"controller.eps_c" = [0.05, 0.1]
)";
}  // namespace

// SIGINT: no new trials, running ones abandoned after the grace time, exit 130; a second run
// finishes the rest, and the result equals an uninterrupted run.
TEST(EndToEnd, InterruptedRunExits130AndResumesToTheSameResults) {
  const fs::path d = TempDir("interrupt");
  Write(d / "s.toml", kLong);
  const pid_t pid = Spawn({"run", (d / "s.toml").string(), "--out", (d / "r").string(), "--grace", "0"}, d / "log");
  // Wait until at least one trial is done, then interrupt.
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'") > 0) break;
  }
  kill(pid, SIGINT);
  EXPECT_EQ(WaitExit(pid), 130) << ReadAll(d / "log");
  const Rows counts = Sql(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'");
  EXPECT_LT(std::stoi(counts[0][0]), 12) << "the run was not interrupted";
  for (const auto& e : fs::directory_iterator(d / "r" / "trajectories"))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  EXPECT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "r").string()).code, 0);
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "ref").string()).code, 0);
  const std::string q = "SELECT key, status, pred_error, state_coverage, full_turns FROM results";
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", q), Sql(d / "ref" / "results.sqlite", q));
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", q).size(), 12u);
}

TEST(EndToEnd, SecondRunOnABusyDirectoryRefusesNamingThePid) {
  const fs::path d = TempDir("busy");
  Write(d / "s.toml", kLong);
  const pid_t pid = Spawn({"run", (d / "s.toml").string(), "--out", (d / "r").string(), "--grace", "0"}, d / "log");
  for (int i = 0; i < 200 && Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials") < 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "r").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output,
            "error: " + (d / "r").string() + " is in use by another homeo process (pid " + std::to_string(pid) + ")\n");
  // Readers work while it runs.
  const auto st = Homeo("status " + (d / "r").string());
  EXPECT_EQ(st.code, 0) << st.output;
  kill(pid, SIGINT);
  EXPECT_EQ(WaitExit(pid), 130) << ReadAll(d / "log");
}

// Trial keys and seeds are the identity of results on disk: a change to them (or to expansion
// order) must be deliberate. Regenerate with: homeo plan studies/quickstart.toml --rows 100.
TEST(EndToEnd, QuickStartPlanMatchesGolden) {
  const auto r = Homeo("plan studies/quickstart.toml --rows 100", HOMEO_SOURCE_DIR);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, ReadAll(fs::path(HOMEO_SOURCE_DIR) / "tests/engine/golden/quickstart.plan"));
}

TEST(EndToEnd, RetryFailedRunsOnlyTheFailedTrialsAgain) {
  const fs::path d = TempDir("retry");
  Write(d / "s.toml", R"([study]
name = "retry"
duration = 30.0
[robot]
kind = "pendulum"
theta0 = 0.5
[sweep.grid]
"robot.max_speed" = [2.0, 1000.0]
)");
  const std::string run = "run " + (d / "s.toml").string() + " --out " + (d / "r").string();
  EXPECT_EQ(Homeo(run).code, 3);
  const auto again = Homeo(run);
  EXPECT_EQ(again.code, 3);
  EXPECT_NE(again.output.find("2 trials, 2 already finished, 0 to run"), std::string::npos) << again.output;
  const auto retry = Homeo(run + " --retry-failed");
  EXPECT_EQ(retry.code, 3);  // the failure is deterministic: it fails again
  EXPECT_NE(retry.output.find("2 trials, 1 already finished, 1 to run"), std::string::npos) << retry.output;
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", "SELECT status, count(*) FROM trials GROUP BY 1"),
            (Rows{{"done", "1"}, {"failed", "1"}}));
}

// A second signal leaves at once, although the first granted the running trials a minute to
// finish (each needs several seconds); the directory still resumes to the full result.
TEST(EndToEnd, SecondSignalExitsAtOnceAndTheDirectoryResumes) {
  const fs::path d = TempDir("twice");
  Write(d / "s.toml", R"([study]
name = "twice"
duration = 36000.0
record_every = 100
snapshot_every = 10000
[robot]
kind = "pendulum"
[sweep.grid]
"controller.eps_c" = [0.05, 0.1]
)");
  const pid_t pid = Spawn({"run", (d / "s.toml").string(), "--out", (d / "r").string(), "--grace", "60"}, d / "log");
  for (int i = 0; i < 400 && Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials") < 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGINT);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGINT);
  EXPECT_EQ(WaitExit(pid), 130) << ReadAll(d / "log");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
  EXPECT_EQ(Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 0)
      << "the trials finished before the second signal: the test proves nothing";
  const auto r = Homeo("resume " + (d / "r").string() + " -q");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 2);
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", "PRAGMA integrity_check")[0][0], "ok");
}

TEST(EndToEnd, EditedSpecReusesUnchangedTrialsAndReportsTheChange) {
  const fs::path d = TempDir("edited");
  Write(d / "s.toml", kSmall);
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "r").string()).code, 0);
  const Rows before =
      Sql(d / "r" / "results.sqlite", "SELECT key, pred_error FROM results WHERE \"controller.eps_c\" = 0.1");
  std::string edited = kSmall;
  edited.replace(edited.find("[0.05, 0.1]"), 11, "[0.1, 0.2, 0.3]");
  Write(d / "s.toml", edited);
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "r").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("the spec changed since the last run in " + (d / "r").string() +
                          ": 8 trials added, 4 removed, 4 unchanged (finished ones are kept)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("12 trials, 4 already finished, 8 to run"), std::string::npos) << r.output;
  EXPECT_EQ(before,
            Sql(d / "r" / "results.sqlite", "SELECT key, pred_error FROM results WHERE \"controller.eps_c\" = 0.1"));
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", "SELECT count(*) FROM results")[0][0], "12");
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", "SELECT count(*) FROM specs")[0][0], "2");  // both versions kept
}

// A first run killed before it created its database leaves only homeo's own files: that resumes.
TEST(EndToEnd, DirectoryOfAFirstRunKilledEarlyResumes) {
  const fs::path d = TempDir("early");
  Write(d / "s.toml", "[study]\nname = \"early\"\nduration = 1.0\n");
  fs::create_directories(d / "r" / "trajectories");
  Write(d / "r" / "study.toml", "partial");
  Write(d / "r" / ".lock", "");
  const auto r = Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "r").string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 1);
  // Someone else's directory is refused, and left alone.
  fs::create_directories(d / "other");
  Write(d / "other" / "notes.txt", "mine");
  const auto o = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "other").string());
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(o.output, "error: " + (d / "other").string() +
                          " is not empty and is not a homeo run directory (no results.sqlite)\n");
  EXPECT_FALSE(fs::exists(d / "other" / ".lock"));
}

TEST(EndToEnd, QueryJsonIsTypedByColumnAndRealsKeepAllDigits) {
  const fs::path d = TempDir("json");
  Write(d / "s.toml", "[study]\nname = \"j\"\nduration = 1.0\n");
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "q").string()).code, 0);
  const auto j = Homeo("query " + (d / "q").string() +
                       " \"SELECT 1 AS i, 0.1 AS r, '5' AS t, NULL AS n, 1.0/3 AS third\" --format json");
  EXPECT_EQ(j.code, 0);
  EXPECT_EQ(j.output, "[{\"i\": 1, \"r\": 0.1, \"t\": \"5\", \"n\": null, \"third\": 0.3333333333333333}]\n");
}

// Every robot records its body pose: /pose with x, y, z and a unit quaternion per row.
TEST(EndToEnd, EveryRobotRecordsItsPose) {
  const fs::path d = TempDir("pose");
  Write(d / "s.toml", R"([study]
name = "pose"
duration = 2.0
warmup = 0.5
[sweep.grid]
"robot.kind" = ["pendulum", "rover", "sphere", "hexapod"]
)");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "out").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  int files = 0;
  for (const auto& e : fs::directory_iterator(d / "out" / "trajectories")) {
    const auto ds = AllDatasets(e.path());
    ASSERT_TRUE(ds.count("pose")) << e.path();
    const auto& pose = ds.at("pose");
    ASSERT_EQ(pose.size(), 200u * 7u) << e.path();
    for (std::size_t row = 0; row < 200; ++row) {
      const double* q = &pose[row * 7 + 3];
      EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-9);
    }
    ++files;
  }
  EXPECT_EQ(files, 4);
}

// A trial whose world ends it as a result (the rover upside down, thesis Ch. 4) is done, not failed:
// its end_reason is recorded, its steps say where it ended, its metrics cover the steps it ran.
TEST(EndToEnd, ATrialThatEndsEarlyIsDoneWithItsReason) {
  const fs::path d = TempDir("ended");
  Write(d / "s.toml", R"([study]
name = "ended"
seed = 1
duration = 10.0
warmup = 0.5
[robot]
kind = "rover"
roll0 = 3.141592653589793
[sweep.grid]
"robot.end_upside_down" = [true, false]
)");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rows = Sql(d / "run" / "results.sqlite",
                        "SELECT \"robot.end_upside_down\", status, steps, end_reason, error, path_length IS NOT NULL "
                        "FROM results ORDER BY 1");
  EXPECT_EQ(rows, (Rows{{"0", "done", "1000", "NULL", "NULL", "1"}, {"1", "done", "100", "upside down", "NULL", "1"}}));
  EXPECT_EQ(Count(d / "run" / "results.sqlite", "SELECT count(*) FROM events WHERE kind = 'ended'"), 1);
}

// A results database of schema version 1 (before trials.end_reason) is migrated when a writer
// opens it: the column is added, NULL for the old trials, the (empty) episode table is created
// (version 3), trials.trajectory_rows is added, NULL (version 4), and nothing else changes.
TEST(Storage, SchemaVersionOneIsMigrated) {
  const fs::path d = TempDir("migrate");
  const fs::path db_path = d / "results.sqlite";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  const char* v1 =
      "CREATE TABLE meta(name TEXT PRIMARY KEY, value TEXT);"
      "INSERT INTO meta VALUES ('schema_version', '1');"
      "CREATE TABLE specs(hash TEXT PRIMARY KEY, submitted_at TEXT NOT NULL, text TEXT NOT NULL);"
      "CREATE TABLE trials(key TEXT PRIMARY KEY, point INTEGER NOT NULL, repetition INTEGER NOT NULL, seed INTEGER "
      "NOT NULL, status TEXT NOT NULL CHECK (status IN ('pending', 'done', 'failed')), active INTEGER NOT NULL "
      "DEFAULT 1, steps INTEGER, wall_time REAL, error TEXT, error_step INTEGER, trajectory TEXT, spec_hash TEXT NOT "
      "NULL, finished_at TEXT);"
      "INSERT INTO trials(key, point, repetition, seed, status, spec_hash) VALUES ('k', 0, 0, 1, 'done', 'h');";
  ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  { auto w = homeo::data::ResultsDb::OpenWriter(db_path.string()); }
  EXPECT_EQ(Sql(db_path, "SELECT value FROM meta WHERE name = 'schema_version'"), (Rows{{"4"}}));
  EXPECT_EQ(Sql(db_path, "SELECT key, status, end_reason, trajectory_rows FROM trials"),
            (Rows{{"k", "done", "NULL", "NULL"}}));
  EXPECT_EQ(Sql(db_path, "SELECT count(*) FROM episode_rows"), (Rows{{"0"}}));
  // A database of a version this homeo does not know is refused.
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE meta SET value = '9' WHERE name = 'schema_version'", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  EXPECT_THROW(homeo::data::ResultsDb::OpenWriter(db_path.string()), homeo::data::StorageError);
}
