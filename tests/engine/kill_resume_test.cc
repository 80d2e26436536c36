// Proof by killing (docs/storage.md): a sweep SIGKILLed at random moments and resumed each time
// ends with every trial done exactly once, an intact database, no temporary file, and metrics and
// trajectories bit-identical to an uninterrupted run.

#include <gtest/gtest.h>

#include <fstream>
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

namespace {

/// The episode each learning run's checkpoint goes on with, by trial key (docs/storage.md
/// "Checkpoints": the first line of checkpoints/KEY.ckpt).
std::map<std::string, int> CheckpointEpisodes(const fs::path& run) {
  std::map<std::string, int> out;
  if (!fs::is_directory(run / "checkpoints")) return out;
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    if (e.path().extension() != ".ckpt") continue;
    std::ifstream in(e.path());
    std::string first;
    std::getline(in, first);
    const auto at = first.find(" episode=");
    if (at != std::string::npos) out[e.path().stem().string()] = std::stoi(first.substr(at + 9));
  }
  return out;
}

/// Kills `homeo run SPEC --checkpoint-every 0` at random moments (up to `max_ms` after each attempt
/// first checkpointed past the last) until `want` kills; after each, every
/// learning run's checkpoint must be at or past the episode its checkpoint had after the kill before
/// (a resumed run goes on from its checkpoint, never from its first episode, so it redoes at most
/// the episodes since its last checkpoint: one interval). Returns the kills; `resumed` counts kills
/// after which some run had got past a checkpoint made in an earlier attempt.
int KillWithCheckpoints(const std::string& spec, const fs::path& run, const fs::path& log, std::uint32_t seed, int want,
                        int min_ms, int max_ms, int& resumed) {
  std::mt19937 rng(seed);
  int kills = 0;
  resumed = 0;
  std::map<std::string, int> before;
  for (int attempt = 0; attempt < 40 && kills < want; ++attempt) {
    const pid_t pid =
        Spawn({"run", spec, "--out", run.string(), "--threads", "2", "--checkpoint-every", "0", "-q"}, log);
    // Killed at a random moment after this attempt has checkpointed past where the last one left
    // (on a loaded machine a fixed delay may end an attempt before it did anything).
    int status = 0;
    bool exited = false;
    for (int waited = 0; waited < 30000; waited += 5) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      bool moved = false;
      for (const auto& [key, episode] : CheckpointEpisodes(run)) {
        const auto it = before.find(key);
        moved = moved || it == before.end() || episode > it->second;
      }
      if (moved) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (exited) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(min_ms, max_ms)(rng)));
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) break;
    ++kills;
    const auto now = CheckpointEpisodes(run);
    bool progressed = false;
    for (const auto& [key, episode] : now) {
      const auto it = before.find(key);
      if (it == before.end()) continue;
      EXPECT_GE(episode, it->second) << key << ": its checkpoint went back (the run started over)";
      progressed = progressed || episode > it->second;
    }
    resumed += progressed ? 1 : 0;
    before = now;
  }
  return kills;
}

/// Episodes, metrics and every dataset of every trajectory of `run` equal `ref`'s, bit for bit.
void ExpectSameLearningRuns(const fs::path& run, const fs::path& ref, std::size_t trials, const std::string& episodes) {
  const fs::path db = run / "results.sqlite";
  EXPECT_EQ(Sql(db, "SELECT count(*), count(DISTINCT trial_key || '/' || episode) FROM episode_rows"),
            (Rows{{episodes, episodes}}));
  const std::string q = "SELECT trial_key, episode, return, t_up, failed, steps FROM episode_rows ORDER BY 1, 2";
  EXPECT_EQ(Sql(db, q), Sql(ref / "results.sqlite", q));
  const std::string m = "SELECT trial_key, name, value FROM metrics ORDER BY 1, 2";
  EXPECT_EQ(Sql(db, m), Sql(ref / "results.sqlite", m));
  const std::string t = "SELECT key, status, steps, trajectory_rows FROM trials ORDER BY 1";
  EXPECT_EQ(Sql(db, t), Sql(ref / "results.sqlite", t));
  const auto a = AllTrajectories(run), b = AllTrajectories(ref);
  ASSERT_EQ(a.size(), trials);
  ASSERT_EQ(b.size(), trials);
  for (const auto& [file, datasets] : a) {
    ASSERT_TRUE(b.count(file)) << file;
    ASSERT_EQ(datasets.size(), b.at(file).size()) << file;
    for (const auto& [name, values] : datasets) {
      const auto& other = b.at(file).at(name);
      ASSERT_EQ(values.size(), other.size()) << file << " " << name;
      EXPECT_EQ(0, std::memcmp(values.data(), other.data(), values.size() * sizeof(double))) << file << " " << name;
    }
  }
  // Nothing of the checkpoints is left once every run ended.
  EXPECT_TRUE(fs::is_empty(run / "checkpoints"));
}

}  // namespace

// Learning runs SIGKILLed at random moments, each checkpointing after every episode: each resumes
// from its checkpoint and ends with its episodes stored once, bit-identical to a run that was never
// interrupted (docs/storage.md "Checkpoints").
TEST(KillResume, LearningRunsResumeFromTheirCheckpointsBitIdentical) {
  const fs::path d = TempDir("kill_rl");
  const std::string spec = (fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume-rl.toml").string();
  const fs::path run = d / "run";
  int resumed = 0;
  const int kills = KillWithCheckpoints(spec, run, d / "log", 20261216, 6, 0, 200, resumed);
  std::cout << kills << " SIGKILLs, " << resumed << " after a resumed run had checkpointed again\n";
  EXPECT_GE(kills, 3);
  EXPECT_GE(resumed, 1) << "no kill came after a run had gone on from its checkpoint";
  const auto last = Homeo("run " + spec + " --out " + run.string() + " --threads 2");
  ASSERT_EQ(last.code, 0) << last.output;
  const fs::path ref = d / "ref";
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref.string() + " --threads 1 -q").code, 0);
  ExpectSameLearningRuns(run, ref, 8, "2400");
}

// The same on the hexapod: the actor-critic and HK-RL (homeokinetic controller, forward model and
// actor-critic, the ODE world started anew each episode).
TEST(KillResume, HexapodLearningRunsResumeFromTheirCheckpointsBitIdentical) {
  const fs::path d = TempDir("kill_rl_hex");
  const std::string spec = (fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume-hexapod.toml").string();
  const fs::path run = d / "run";
  int resumed = 0;
  const int kills = KillWithCheckpoints(spec, run, d / "log", 20261225, 5, 0, 300, resumed);
  std::cout << kills << " SIGKILLs, " << resumed << " after a resumed run had checkpointed again\n";
  EXPECT_GE(kills, 2);
  EXPECT_GE(resumed, 1) << "no kill came after a run had gone on from its checkpoint";
  ASSERT_EQ(Homeo("run " + spec + " --out " + run.string() + " --threads 2 -q").code, 0);
  const fs::path ref = d / "ref";
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref.string() + " --threads 2 -q").code, 0);
  ExpectSameLearningRuns(run, ref, 2, "80");
}

// SIGTERM (Slurm's --signal, a pre-emption): the learning runs checkpoint at their next episode
// boundary and the run exits 130 at once, without waiting for them; resumed, they end as an
// uninterrupted run does. With --scratch the checkpoints are published into the run directory too.
TEST(KillResume, SigtermCheckpointsLearningRunsAndTheyResumeFromThere) {
  const fs::path d = TempDir("term_rl");
  const std::string spec = (fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume-rl.toml").string();
  for (const bool scratch : {false, true}) {
    const fs::path run = d / (scratch ? "staged" : "run");
    std::vector<std::string> args = {"run",  spec, "--out", run.string(), "--threads", "2", "--checkpoint-every",
                                     "1000", "-q"};
    if (scratch) args.insert(args.end(), {"--scratch", (d).string()});
    const pid_t pid = Spawn(args, d / "log");
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    int status = 0;
    ASSERT_NE(waitpid(pid, &status, WNOHANG), pid) << "finished before it could be stopped: " << ReadAll(d / "log");
    const auto t0 = std::chrono::steady_clock::now();
    kill(pid, SIGTERM);
    waitpid(pid, &status, 0);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(WIFEXITED(status)) << ReadAll(d / "log");
    EXPECT_EQ(WEXITSTATUS(status), 130) << ReadAll(d / "log");
    EXPECT_LT(took, 8.0) << "the learning runs were not stopped at their next episode";
    const auto episodes = CheckpointEpisodes(run);
    EXPECT_FALSE(episodes.empty()) << "no checkpoint in " << run;
    for (const auto& [key, episode] : episodes) EXPECT_GT(episode, 0) << key;
    const auto st = Homeo("status " + run.string());
    EXPECT_NE(st.output.find("learning runs going on from a checkpoint: " + std::to_string(episodes.size())),
              std::string::npos)
        << st.output;
    EXPECT_NE(st.output.find(episodes.begin()->first + " at episode " + std::to_string(episodes.begin()->second)),
              std::string::npos)
        << st.output;
    const auto again = Homeo("resume " + run.string() + " --threads 2" + (scratch ? " --scratch " + d.string() : ""));
    ASSERT_EQ(again.code, 0) << again.output;
    EXPECT_NE(again.output.find("go on from their checkpoints"), std::string::npos) << again.output;
  }
  const fs::path ref = d / "ref";
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref.string() + " --threads 2 -q").code, 0);
  ExpectSameLearningRuns(d / "run", ref, 8, "2400");
  ExpectSameLearningRuns(d / "staged", ref, 8, "2400");
}

// A checkpoint that does not fit its trial (here: cut short) fails that trial with what to do, and
// goes with the record; --retry-failed runs the trial from its first episode, as an uninterrupted
// run gives it.
TEST(KillResume, ACheckpointThatDoesNotFitFailsItsTrialAndRetryRunsItAfresh) {
  const fs::path d = TempDir("bad_ckpt");
  const std::string spec = (fs::path(HOMEO_SOURCE_DIR) / "tests/specs/kill-resume-rl.toml").string();
  const fs::path run = d / "run";
  const pid_t pid =
      Spawn({"run", spec, "--out", run.string(), "--threads", "2", "--checkpoint-every", "1000", "-q"}, d / "log");
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  kill(pid, SIGTERM);
  ASSERT_EQ(WaitExit(pid), 130) << ReadAll(d / "log");
  const auto episodes = CheckpointEpisodes(run);
  ASSERT_FALSE(episodes.empty());
  const fs::path bad = run / "checkpoints" / (episodes.begin()->first + ".ckpt");
  fs::resize_file(bad, fs::file_size(bad) - 9);
  const auto again = Homeo("resume " + run.string() + " --threads 2 -q");
  EXPECT_EQ(again.code, 3) << again.output;
  const auto failed = Sql(run / "results.sqlite", "SELECT key, error FROM trials WHERE status = 'failed'");
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0][0], episodes.begin()->first);
  EXPECT_NE(failed[0][1].find("does not fit this trial"), std::string::npos) << failed[0][1];
  EXPECT_NE(failed[0][1].find("--retry-failed"), std::string::npos) << failed[0][1];
  EXPECT_FALSE(fs::exists(bad));
  ASSERT_EQ(Homeo("resume " + run.string() + " --threads 2 --retry-failed -q").code, 0);
  const fs::path ref = d / "ref";
  ASSERT_EQ(Homeo("run " + spec + " --out " + ref.string() + " --threads 2 -q").code, 0);
  ExpectSameLearningRuns(run, ref, 8, "2400");
}
