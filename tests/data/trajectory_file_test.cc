#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"
#include "homeo/data/trajectory_file.h"

using namespace homeo::data;
namespace fs = std::filesystem;

namespace {
fs::path Tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("homeo_data_" + name + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
std::vector<SeriesSpec> Layout() {
  return {{"t", 0, 1, "s", {}}, {"x", 0, 2, "", {"a", "b"}}, {"controller/C", 2, 3, "", {}}};
}
}  // namespace

TEST(TrajectoryFile, WritesTmpThenRenamesOnCommit) {
  const fs::path d = Tmp("commit");
  const std::string path = (d / "k.h5").string();
  {
    TrajectoryFile f(path, Layout(), {"k", 42, "s", "{\"a\": 1}", "0.1", "m1"});
    EXPECT_TRUE(fs::exists(path + ".tmp"));
    EXPECT_FALSE(fs::exists(path));
    for (int c = 0; c < 3; ++c) {
      TrajectoryChunk ch;
      ch.data = {{1.0 * c, 1.0 * c + 0.5}, {1, 2, 3, 4}, {1, 2, 3, 4, 5, 6}};
      f.Append(ch);
    }
    f.Commit();
  }
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  ASSERT_TRUE(IsReadableTrajectory(path));
  std::vector<std::uint64_t> dims;
  const auto t = ReadDataset(path, "t", &dims);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{6}));
  EXPECT_EQ(t, (std::vector<double>{0, 0.5, 1, 1.5, 2, 2.5}));
  ReadDataset(path, "x", &dims);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{6, 2}));
  const auto c = ReadDataset(path, "controller/C", &dims);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{3, 2, 3}));
  EXPECT_EQ(c[6], 1.0);
  EXPECT_EQ(ReadRootAttribute(path, "key"), "k");
  EXPECT_EQ(ReadRootAttribute(path, "parameters"), "{\"a\": 1}");
}

TEST(TrajectoryFile, AbandonedFileLeavesNothing) {
  const fs::path d = Tmp("abandon");
  const std::string path = (d / "k.h5").string();
  { TrajectoryFile f(path, Layout(), {"k", 1, "s", "{}", "0.1", "m1"}); }
  EXPECT_TRUE(fs::is_empty(d));
}

TEST(TrajectoryFile, RejectsPartialRowsAndUnwritableDirectories) {
  const fs::path d = Tmp("bad");
  TrajectoryFile f((d / "k.h5").string(), Layout(), {"k", 1, "s", "{}", "0.1", "m1"});
  TrajectoryChunk ch;
  ch.data = {{1.0}, {1, 2, 3}, {}};
  EXPECT_THROW(f.Append(ch), StorageError);
  EXPECT_THROW(TrajectoryFile("/nonexistent/dir/k.h5", Layout(), {"k", 1, "s", "{}", "", ""}), StorageError);
  EXPECT_FALSE(IsReadableTrajectory((d / "missing.h5").string()));
}

TEST(ResultsDb, PlanRecordAndView) {
  const fs::path d = Tmp("db");
  const std::string path = (d / "r.sqlite").string();
  {
    auto db = ResultsDb::OpenWriter(path);
    std::vector<PlannedTrial> plan = {{"k1", 11, 0, 0, {{"a.x", 1.5}, {"a.kind", std::string("q")}}},
                                      {"k2", 12, 0, 1, {{"a.x", 1.5}, {"a.kind", std::string("q")}}}};
    db.RegisterPlan("s", 1, "h", "text", plan, {"m1", "m2"});
    EXPECT_EQ(db.Counts().pending, 2);
    db.Begin();
    TrialRecord r;
    r.key = "k1";
    r.metrics = {{"m1", 0.25}, {"m2", std::nan("")}};
    db.Record(r);
    db.Commit();
    EXPECT_EQ(db.Counts().done, 1);
    TrialRecord bad;
    bad.key = "nope";
    db.Begin();
    EXPECT_THROW(db.Record(bad), StorageError);
    db.Commit();
  }
  auto rd = ResultsDb::OpenReader(path);
  const auto t = rd.Query("SELECT key, status, \"a.x\", \"a.kind\", m1, m2 FROM results");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(*t.rows[0][1], "done");
  EXPECT_EQ(*t.rows[0][2], "1.5");
  EXPECT_EQ(*t.rows[0][3], "q");
  EXPECT_EQ(*t.rows[0][4], "0.25");
  EXPECT_FALSE(t.rows[0][5].has_value());  // NaN metric is NULL
  EXPECT_EQ(*t.rows[1][1], "pending");
  EXPECT_THROW(rd.Query("DELETE FROM trials"), StorageError);
  EXPECT_THROW(ResultsDb::OpenReader((d / "none.sqlite").string()), StorageError);
}

// Chunks encoded by the producer (shuffle + zlib, stored mantissa planes) and written with
// H5Dwrite_chunk read back exactly through HDF5's own filters, including a padded last chunk.
TEST(TrajectoryFile, ProducerEncodedChunksReadBackExactly) {
  const fs::path d = Tmp("encoded");
  const std::string path = (d / "e.h5").string();
  const int rows = 64;
  std::vector<SeriesSpec> layout = {
      {"t", 0, 1, "s", {}, rows}, {"x", 0, 3, "", {"a", "b", "c"}, rows}, {"controller/C", 1, 2, "", {}}};
  std::vector<double> all_t, all_x;
  {
    TrajectoryFile f(path, layout, {"e", 1, "s", "{}", "", ""});
    std::uint64_t state = 12345;
    for (int block = 0; block < 4; ++block) {
      const int n = block < 3 ? rows : 17;  // last block is partial
      TrajectoryChunk ch;
      ch.data.resize(3);
      for (int r = 0; r < n; ++r) {
        const double t = (block * rows + r) * 0.01;
        ch.data[0].push_back(t);
        for (int c = 0; c < 3; ++c) {
          state = state * 6364136223846793005ULL + 1442695040888963407ULL;
          ch.data[1].push_back(static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5);
        }
      }
      ch.data[2] = {1.0 * block, 2.0 * block};
      all_t.insert(all_t.end(), ch.data[0].begin(), ch.data[0].end());
      all_x.insert(all_x.end(), ch.data[1].begin(), ch.data[1].end());
      EncodeFullChunks(ch, layout, true);
      ASSERT_EQ(ch.encoded.size(), 3u);
      EXPECT_EQ(ch.encoded[0].rows, static_cast<std::uint64_t>(n));
      EXPECT_EQ(ch.encoded[1].rows, static_cast<std::uint64_t>(n));
      EXPECT_TRUE(ch.data[1].empty());
      EXPECT_EQ(ch.encoded[2].rows, 0u);  // snapshots go through the writer's filters
      f.Append(ch);
    }
    f.Commit();
  }
  std::vector<std::uint64_t> dims;
  EXPECT_EQ(ReadDataset(path, "t", &dims), all_t);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{3 * 64 + 17}));
  EXPECT_EQ(ReadDataset(path, "x", &dims), all_x);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{3 * 64 + 17, 3}));
  EXPECT_EQ(ReadDataset(path, "controller/C", &dims).back(), 6.0);
}

// Snapshot series with a producer-chosen chunk are encoded by the producer too: a full chunk of
// snapshots, and a partial one only when the producer says it is its last (padded, and the
// padding not read back). The matrices read back exactly, in the file's K×rows×cols shape.
TEST(TrajectoryFile, ProducerEncodedSnapshotsReadBackExactly) {
  const fs::path d = Tmp("encoded-snapshots");
  const std::string path = (d / "s.h5").string();
  std::vector<SeriesSpec> layout = {
      {"snapshot_t", 0, 1, "s", {}, 4, 4}, {"model/A", 2, 3, "", {}, 4, 4}, {"controller/C", 3, 3, "", {}, 8, 8}};
  std::vector<double> t, a, c;
  for (int k = 0; k < 4; ++k) {
    t.push_back(0.5 * k);
    for (int e = 0; e < 6; ++e) a.push_back(std::sin(1.0 + k * 6 + e));
  }
  for (int e = 0; e < 3 * 9; ++e) c.push_back(std::cos(0.1 * e) * 1e-3);  // 3 of its 8 snapshots
  {
    TrajectoryFile f(path, layout, {"s", 1, "s", "{}", "", ""});
    TrajectoryChunk ch;
    ch.data = {t, a, c};
    TrajectoryChunk not_last = ch;
    EncodeFullChunks(not_last, layout, false);
    ASSERT_EQ(not_last.encoded.size(), 3u);
    EXPECT_EQ(not_last.encoded[1].rows, 4u);  // full: encoded
    EXPECT_EQ(not_last.encoded[2].rows, 0u);  // partial and not the last chunk: left raw
    EXPECT_EQ(not_last.data[2], c);
    EncodeFullChunks(ch, layout, true);
    EXPECT_EQ(ch.encoded[0].rows, 4u);
    EXPECT_EQ(ch.encoded[1].rows, 4u);
    EXPECT_EQ(ch.encoded[2].rows, 3u);
    f.Append(ch);
    f.Commit();
  }
  std::vector<std::uint64_t> dims;
  EXPECT_EQ(ReadDataset(path, "snapshot_t", &dims), t);
  EXPECT_EQ(ReadDataset(path, "model/A", &dims), a);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{4, 2, 3}));
  EXPECT_EQ(ReadDataset(path, "controller/C", &dims), c);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{3, 3, 3}));
}

// Identical trials give byte-identical files, whenever they are written: no object (root group,
// the groups of "controller/C", datasets) carries a creation time (resume and merge compare files
// byte for byte). The two files are written more than a second apart, the timestamps' resolution.
TEST(TrajectoryFile, TheSameContentWrittenLaterGivesTheSameBytes) {
  const fs::path d = Tmp("identical");
  auto write = [&](const std::string& name) {
    const std::string path = (d / name).string();
    TrajectoryFile f(path, Layout(), {"k", 42, "s", "{}", "0.1", "m1"});
    TrajectoryChunk ch;
    ch.data = {{0.0, 0.5}, {1, 2, 3, 4}, {1, 2, 3, 4, 5, 6}};
    f.Append(ch);
    f.Commit();
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string a = write("a.h5");
  ::sleep(2);
  const std::string b = write("b.h5");
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "the files differ";
}

// A learning run's checkpoint keeps a copy of its file so far (SaveCopy); resumed from the copy,
// the file goes on where the copy ends, whatever was appended after it, and ends with the rows an
// uninterrupted file has, raw and encoded alike.
TEST(TrajectoryFile, ResumedFromASavedCopyEqualsAnUninterruptedFile) {
  const fs::path d = Tmp("resume");
  std::vector<SeriesSpec> layout = Layout();
  layout[0].chunk_rows = 2;  // "t" arrives in encoded blocks of 2 rows
  const TrajectoryAttributes attrs{"k", 7, "s", "{}", "0.1", "m1"};
  auto chunk = [&](int c) {
    TrajectoryChunk ch;
    ch.data = {{1.0 * c, 1.0 * c + 0.5}, {1.0 * c, 2, 3, -0.0 * c}, {1, 2, 3, 4, 5, std::nan("") + c}};
    EncodeFullChunks(ch, layout, false);
    return TakeForSending(ch);
  };
  const std::string whole = (d / "whole.h5").string(), resumed = (d / "resumed.h5").string();
  {
    TrajectoryFile f(whole, layout, attrs);
    for (int c = 0; c < 5; ++c) f.Append(chunk(c));
    f.Commit();
  }
  const std::string copy = (d / "k.ckpt.h5").string();
  {
    TrajectoryFile f(resumed, layout, attrs);
    f.Append(chunk(0));
    f.Append(chunk(1));
    f.SaveCopy(copy);
    EXPECT_FALSE(fs::exists(copy + ".tmp"));
    f.Append(chunk(2));  // after the copy: lost with the process
    f.Append(chunk(3));
  }  // abandoned (a kill): the .tmp is gone
  EXPECT_FALSE(fs::exists(resumed + ".tmp"));
  {
    auto f = TrajectoryFile::Resume(resumed, layout, copy);
    EXPECT_EQ(f->Rows(), 4);
    for (int c = 2; c < 5; ++c) f->Append(chunk(c));
    f->SaveCopy(copy);  // a second checkpoint of a resumed file
    f->Commit();
  }
  for (const char* ds : {"t", "x", "controller/C"}) {
    std::vector<std::uint64_t> da, db;
    const auto a = ReadDataset(whole, ds, &da), b = ReadDataset(resumed, ds, &db);
    EXPECT_EQ(da, db) << ds;
    ASSERT_EQ(a.size(), b.size()) << ds;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0) << ds;
  }
  EXPECT_EQ(ReadRootAttribute(resumed, "key"), "k");
  // A copy whose datasets are not the trial's is refused.
  std::vector<SeriesSpec> other = layout;
  other[1].columns = 3;
  EXPECT_THROW(TrajectoryFile::Resume((d / "other.h5").string(), other, copy), StorageError);
}
