// Storage faults: a failed write (file-size limit) and a full disk (small tmpfs) end the run with
// a clean error and a non-zero exit; once the space is back the directory resumes, nothing is
// corrupt and nothing committed is lost.

#include <gtest/gtest.h>
#include <sys/mount.h>

#include "util.h"

using namespace homeo_test;

namespace {

// 16 pendulum trials of about 0.9 MB of trajectory each.
const char* kSpec = R"([study]
name = "fault"
repetitions = 4
duration = 120.0
[robot]
kind = "pendulum"
[sweep.grid]
"controller.eps_c" = [0.02, 0.05, 0.1, 0.2]
)";

const std::string kMetrics =
    "SELECT t.key, t.status, m.name, m.value FROM trials t JOIN metrics m ON m.trial_key = t.key "
    "ORDER BY 1, 3";

void ExpectCompleteAndEqualToReference(const fs::path& run, const fs::path& spec, const fs::path& ref) {
  ASSERT_EQ(Homeo("run " + spec.string() + " -q --out " + ref.string()).code, 0);
  EXPECT_EQ(Sql(run / "results.sqlite", "PRAGMA integrity_check")[0][0], "ok");
  EXPECT_EQ(Count(run / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 16);
  EXPECT_EQ(Sql(run / "results.sqlite", kMetrics), Sql(ref / "results.sqlite", kMetrics));
  for (const auto& e : fs::directory_iterator(ref / "trajectories")) {
    const auto a = AllDatasets(e.path()), b = AllDatasets(run / "trajectories" / e.path().filename());
    ASSERT_EQ(a.size(), b.size()) << e.path().filename();
    for (const auto& [name, v] : a)
      EXPECT_EQ(0, std::memcmp(v.data(), b.at(name).data(), v.size() * sizeof(double))) << name;
  }
  for (const auto& e : fs::recursive_directory_iterator(run)) EXPECT_NE(e.path().extension(), ".tmp");
}

}  // namespace

TEST(StorageFaults, FailedWriteGivesACleanErrorAndTheDirectoryResumes) {
  const fs::path d = TempDir("fsize");
  Write(d / "s.toml", kSpec);
  // Files may not grow past 600 KiB: the first trajectory that does fails to write (EFBIG).
  const std::string cmd = "bash -c 'ulimit -f 600; exec " + std::string(HOMEO_BINARY) + " run " +
                          (d / "s.toml").string() + " --out " + (d / "r").string() + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << out;
  EXPECT_NE(out.find("error: storage: HDF5:"), std::string::npos) << out;
  EXPECT_NE(out.find("(File too large)"), std::string::npos) << out;
  EXPECT_EQ(Sql(d / "r" / "results.sqlite", "PRAGMA integrity_check")[0][0], "ok");
  EXPECT_EQ(Count(d / "r" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 0);
  const auto r = Homeo("run " + (d / "s.toml").string() + " -q --out " + (d / "r").string());
  EXPECT_EQ(r.code, 0) << r.output;
  ExpectCompleteAndEqualToReference(d / "r", d / "s.toml", d / "ref");
}

TEST(StorageFaults, DiskFullGivesACleanErrorAndTheDirectoryResumesWhenSpaceIsBack) {
  const fs::path d = TempDir("diskfull");
  Write(d / "s.toml", kSpec);
  const fs::path mnt = d / "disk";
  fs::create_directories(mnt);
  if (mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=6m") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs here (" << std::strerror(errno)
                 << "); the file-size test covers failed writes";
  struct Unmount {
    fs::path p;
    ~Unmount() { umount2(p.c_str(), MNT_DETACH); }
  } unmount{mnt};
  const fs::path run = mnt / "r";
  const auto full = Homeo("run " + (d / "s.toml").string() + " --out " + run.string());
  EXPECT_EQ(full.code, 1) << full.output;
  EXPECT_NE(full.output.find("error: storage:"), std::string::npos) << full.output;
  const long done = Count(run / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'");
  EXPECT_LT(done, 16) << "the disk never filled";  // how many got in first depends on timing
  EXPECT_EQ(Sql(run / "results.sqlite", "PRAGMA integrity_check")[0][0], "ok");
  const Rows committed = Sql(run / "results.sqlite", kMetrics);
  // Space is back.
  ASSERT_EQ(mount("tmpfs", mnt.c_str(), "tmpfs", MS_REMOUNT, "size=64m"), 0) << std::strerror(errno);
  const auto r = Homeo("run " + (d / "s.toml").string() + " -q --out " + run.string());
  EXPECT_EQ(r.code, 0) << r.output;
  // Nothing committed was lost or changed.
  const Rows after = Sql(run / "results.sqlite", kMetrics);
  for (const auto& row : committed) EXPECT_NE(std::find(after.begin(), after.end(), row), after.end());
  ExpectCompleteAndEqualToReference(run, d / "s.toml", d / "ref");
}
