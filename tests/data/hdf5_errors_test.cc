// HDF5 failures reach the caller as StorageError with HDF5's own error stack after the
// message's usual beginning ("HDF5: <what> failed", then the system error, if any).

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "homeo/data/storage_error.h"
#include "homeo/data/trajectory_file.h"

using namespace homeo::data;
namespace fs = std::filesystem;

namespace {
fs::path Tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("homeo_hdf5err_" + name + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const StorageError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no StorageError";
  return "";
}

bool StartsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

/// A committed trajectory with a time series "t" of `rows` rows.
std::string Trajectory(const fs::path& d, int rows) {
  const std::string path = (d / "k.h5").string();
  TrajectoryFile f(path, {{"t", 0, 1, "s", {}}}, {"k", 1, "s", "{}", "0.1", "m1"});
  TrajectoryChunk ch;
  ch.data = {std::vector<double>(static_cast<std::size_t>(rows), 1.5)};
  f.Append(ch);
  f.Commit();
  return path;
}
}  // namespace

TEST(Hdf5Errors, OpeningAFileThatIsNotHdf5CarriesTheErrorStack) {
  const fs::path d = Tmp("nothdf5");
  const std::string path = (d / "plain.h5").string();
  std::ofstream(path) << std::string(4096, 'x');
  const std::string msg = ErrorOf([&] { ReadDataset(path, "t"); });
  EXPECT_TRUE(StartsWith(msg, "HDF5: open " + path + " failed (HDF5: H5Fopen")) << msg;
  EXPECT_NE(msg.find("signature"), std::string::npos) << msg;  // detected in the superblock reader
  EXPECT_EQ(msg.back(), ')') << msg;
  // Major and minor messages come with each entry.
  EXPECT_NE(msg.find(" ["), std::string::npos) << msg;
}

TEST(Hdf5Errors, TruncatedFileAndMissingDataset) {
  const fs::path d = Tmp("truncated");
  const std::string path = Trajectory(d, 20000);
  EXPECT_EQ(ReadDataset(path, "t").size(), 20000u);
  const std::string missing = ErrorOf([&] { ReadDataset(path, "nosuch"); });
  EXPECT_TRUE(StartsWith(missing, "HDF5: open dataset nosuch in " + path + " failed (HDF5: H5Dopen2")) << missing;

  fs::resize_file(path, fs::file_size(path) / 2);
  const std::string truncated = ErrorOf([&] { ReadDataset(path, "t"); });
  EXPECT_TRUE(StartsWith(truncated, "HDF5: open " + path + " failed (HDF5: H5Fopen")) << truncated;
  EXPECT_NE(truncated.find("truncated"), std::string::npos) << truncated;
  // The stack was cleared after the first error: the second one does not repeat it.
  EXPECT_EQ(truncated.find("H5Dopen2"), std::string::npos) << truncated;
  const std::string attr = ErrorOf([&] { ReadRootAttribute(path, "key"); });
  EXPECT_TRUE(StartsWith(attr, "HDF5: open " + path + " failed (HDF5: H5Fopen")) << attr;
}

// A write that the file-size limit stops (EFBIG, as on a full disk): the system error stays
// where it was, HDF5's stack follows it. Run in a child process, which alone has the limit.
TEST(Hdf5Errors, FailedWriteKeepsTheSystemErrorAndAddsTheStack) {
  const fs::path d = Tmp("fsize");
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{256 * 1024, 256 * 1024};
    setrlimit(RLIMIT_FSIZE, &limit);
    std::string msg = "no error";
    int code = 1;
    try {
      TrajectoryFile f((d / "k.h5").string(), {{"x", 0, 4, "", {}}}, {"k", 1, "s", "{}", "", ""}, 0);
      std::mt19937_64 rng(1);
      std::uniform_real_distribution<double> u(-1, 1);
      for (int i = 0; i < 100; ++i) {
        TrajectoryChunk ch;
        ch.data.resize(1);
        for (int k = 0; k < 4 * 1024; ++k) ch.data[0].push_back(u(rng));
        f.Append(ch);
      }
    } catch (const StorageError& e) {
      msg = e.what();
      code = 0;
    }
    if (write(fds[1], msg.data(), msg.size()) < 0) code = 2;
    _exit(code);
  }
  close(fds[1]);
  std::string msg;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << msg;
  EXPECT_TRUE(StartsWith(msg, "HDF5: ")) << msg;
  const auto sys = msg.find(" failed (File too large) (HDF5: H5");
  EXPECT_NE(sys, std::string::npos) << msg;
  // HDF5's file driver entry, deepest in the stack, names the system error too.
  EXPECT_NE(msg.find("'File too large'", sys + 30), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;  // one line, though the driver's text has a newline
}
