// Proof by killing (docs/storage.md): a sweep SIGKILLed at random moments and resumed each time
// ends with every trial done exactly once, an intact database, no temporary file, and metrics and
// trajectories bit-identical to an uninterrupted run.

#include <gtest/gtest.h>

#include <iostream>
#include <chrono>
#include <csignal>
#include <random>
#include <set>
#include <thread>

#include "util.h"

using namespace homeo_test;

namespace {

// 48 short trials: two worlds, a 4x3 grid, 2 repetitions (shared with tests/torture/kill-resume.sh).
const fs::path kSweep = fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume.toml";

std::map<std::string, std::map<std::string, std::vector<double>>> AllTrajectories(const fs::path& run) {
  std::map<std::string, std::map<std::string, std::vector<double>>> out;
  for (const auto& e : fs::directory_iterator(run / "trajectories")) out[e.path().filename()] = AllDatasets(e.path());
  return out;
}

}  // namespace

TEST(KillResume, RandomSigkillsLoseAndDuplicateNothing) {
  const fs::path d = TempDir("kill");
  fs::copy_file(kSweep, d / "s.toml", fs::copy_options::overwrite_existing);
  const std::string spec = (d / "s.toml").string(), run = (d / "run").string();

  std::mt19937 rng(20261212);  // the test's own schedule of kill times, fixed
  int kills = 0, attempts = 0;
  std::vector<std::string> done_after_kill;
  while (kills < 12 && attempts < 60) {
    ++attempts;
    const pid_t pid = Spawn({"run", spec, "--out", run, "--threads", "2", "-q"}, d / "log");
    const int ms = std::uniform_int_distribution<int>(30, 260)(rng);
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {  // it finished before the kill
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadAll(d / "log");
      break;
    }
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    // It may finish between the check above and the kill (seen on a loaded machine): that is the
    // end of the sweep, not an error.
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) break;
    ASSERT_TRUE(WIFSIGNALED(status)) << "exited on its own with status " << status << ": " << ReadAll(d / "log");
    ++kills;
    done_after_kill.push_back(
        std::to_string(Count(fs::path(run) / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'")));
  }
  std::string progress;
  for (const auto& n : done_after_kill) progress += n + " ";
  std::cout << kills << " SIGKILLs; trials done after each: " << progress << "\n";
  EXPECT_GE(kills, 10) << "the sweep finished before it could be killed 10 times";
  const auto last = Homeo("run " + spec + " --out " + run + " --threads 2");
  ASSERT_EQ(last.code, 0) << last.output;

  // Every trial done exactly once; the database intact; nothing temporary left.
  const fs::path db = fs::path(run) / "results.sqlite";
  EXPECT_EQ(Sql(db, "PRAGMA integrity_check"), (Rows{{"ok"}}));
  EXPECT_EQ(Sql(db, "SELECT status, count(*), count(DISTINCT key) FROM trials GROUP BY status"),
            (Rows{{"done", "48", "48"}}));
  EXPECT_EQ(Sql(db, "SELECT count(*) FROM metrics")[0][0],
            std::to_string(48 * 5 + 24 * 1 + 24 * 5));  // 5 per trial, toy1d 1, pendulum 5
  for (const auto& e : fs::recursive_directory_iterator(run)) EXPECT_NE(e.path().extension(), ".tmp") << e.path();

  // Bit-identical to an uninterrupted run of the same spec.
  const std::string ref = (d / "ref").string();
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref + " --threads 2 -q").code, 0);
  const std::string q =
      "SELECT t.key, t.status, m.name, m.value FROM trials t JOIN metrics m "
      "ON m.trial_key = t.key ORDER BY 1, 3";
  EXPECT_EQ(Sql(db, q), Sql(fs::path(ref) / "results.sqlite", q));
  const auto a = AllTrajectories(run), b = AllTrajectories(ref);
  ASSERT_EQ(a.size(), 48u);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [file, datasets] : a) {
    ASSERT_TRUE(b.count(file)) << file;
    ASSERT_EQ(datasets.size(), b.at(file).size()) << file;
    for (const auto& [name, values] : datasets) {
      const auto& other = b.at(file).at(name);
      ASSERT_EQ(values.size(), other.size()) << file << " " << name;
      EXPECT_EQ(0, std::memcmp(values.data(), other.data(), values.size() * sizeof(double))) << file << " " << name;
    }
  }
}

// Learning runs killed at random moments: a killed run starts again from its first episode on
// resume (docs/rl.md), so each ends with its episodes stored once, bit-identical to a run that was
// never interrupted.
TEST(KillResume, LearningRunsRestartAndEndBitIdentical) {
  const fs::path d = TempDir("kill_rl");
  const std::string spec = (fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume-rl.toml").string();
  const std::string run = (d / "run").string();
  std::mt19937 rng(20261216);
  int kills = 0;
  for (int attempt = 0; attempt < 30 && kills < 5; ++attempt) {
    const pid_t pid = Spawn({"run", spec, "--out", run, "--threads", "2", "-q"}, d / "log");
    std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(40, 400)(rng)));
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) break;
    ++kills;
  }
  std::cout << kills << " SIGKILLs\n";
  EXPECT_GE(kills, 1);
  ASSERT_EQ(Homeo("run " + spec + " --out " + run + " --threads 2 -q").code, 0);
  const std::string ref = (d / "ref").string();
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref + " --threads 1 -q").code, 0);
  const fs::path db = fs::path(run) / "results.sqlite";
  EXPECT_EQ(Sql(db, "SELECT count(*), count(DISTINCT trial_key || '/' || episode) FROM episode_rows"),
            (Rows{{"2400", "2400"}}));
  const std::string q = "SELECT trial_key, episode, return, t_up, failed, steps FROM episode_rows ORDER BY 1, 2";
  EXPECT_EQ(Sql(db, q), Sql(fs::path(ref) / "results.sqlite", q));
  const std::string m = "SELECT trial_key, name, value FROM metrics ORDER BY 1, 2";
  EXPECT_EQ(Sql(db, m), Sql(fs::path(ref) / "results.sqlite", m));
  const auto a = AllTrajectories(run), b = AllTrajectories(ref);
  ASSERT_EQ(a.size(), 8u);
  for (const auto& [file, datasets] : a)
    for (const auto& [name, values] : datasets) {
      const auto& other = b.at(file).at(name);
      ASSERT_EQ(values.size(), other.size()) << file << " " << name;
      EXPECT_EQ(0, std::memcmp(values.data(), other.data(), values.size() * sizeof(double))) << file << " " << name;
    }
}
