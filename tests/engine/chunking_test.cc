// How rows are cut into chunks must not change what is stored: the same trial recorded with small
// chunks (most of them encoded on the worker, EncodeFullChunks, and a last partial one) and with
// one chunk larger than the whole trial (nothing encoded on the worker: the writer's own HDF5
// filters; 65,536 rows) gives the same datasets, value for value. For a homeokinetic trial (Recorder) and a
// learning run (the learning recorder, whose length is not known in advance).

#include <gtest/gtest.h>

#include <cmath>

#include <cstring>
#include <string>

#include "homeo/run/trial.h"
#include "homeo/run/writer.h"
#include "homeo/spec/spec.h"
#include "util.h"

namespace homeo::engine {
namespace {

using namespace homeo_test;

std::map<std::string, std::vector<double>> Recorded(const std::string& spec_text, std::size_t chunk_rows,
                                                    const fs::path& dir) {
  const Spec spec = ParseSpecText(spec_text, "<chunking>");
  const Trial trial = Expand(spec).front();
  fs::create_directories(dir);
  Writer writer([dir](const std::string& key) { return (dir / (key + ".h5")).string(); }, nullptr);
  TrialOptions o;
  o.study = &spec.study;
  o.chunk_rows = chunk_rows;
  const TrialRun run = RunTrial(trial, o, &writer);
  writer.Stop();
  EXPECT_FALSE(writer.failed()) << writer.error();
  EXPECT_FALSE(run.record.failed) << run.record.error;
  return AllDatasets(dir / (trial.key + ".h5"));
}

/// Bitwise equality, NaN included (the first row's xhat is NaN).
bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void ExpectSameData(const std::string& spec_text, std::size_t small_chunk, const std::string& name) {
  const fs::path d = TempDir("chunking-" + name);
  const auto small = Recorded(spec_text, small_chunk, d / "small");
  const auto whole = Recorded(spec_text, 65536, d / "whole");  // more rows than any of these trials
  ASSERT_FALSE(whole.empty());
  EXPECT_GT(whole.at("t").size(), 3 * small_chunk) << "the trial must span several small chunks";
  ASSERT_EQ(small.size(), whole.size());
  for (const auto& [set, values] : whole) {
    ASSERT_TRUE(small.count(set)) << set;
    EXPECT_TRUE(SameBits(small.at(set), values)) << set << " differs between chunkings";
  }
}

TEST(Chunking, AHomeokineticTrialStoresTheSameRowsWhateverItsChunks) {
  // 2,000 rows in chunks of at most 300: seven chunks of 286 (equal lengths), the last one full.
  ExpectSameData("[study]\nname = \"c\"\nduration = 20.0\nsnapshot_every = 50\n[robot]\nkind = \"sphere\"\n", 300,
                 "sphere");
  // 1,999 rows: the last chunk is one row short and is padded on the worker.
  ExpectSameData("[study]\nname = \"c\"\nduration = 19.99\n[robot]\nkind = \"rover\"\n", 300, "rover");
}

// Snapshots every step: 2,000 of them (rows in chunks of at most 300), in chunks of their own of
// equal length (five of 400 for a 3×3 matrix, at most 455; two of 1,000 for a 3×1 vector, at
// most 1,365), each encoded on the worker when full. snapshot_t must come out as the rows' t,
// and every matrix series as long.
TEST(Chunking, SnapshotsInSeveralChunksComeOutWholeAndInOrder) {
  const fs::path d = TempDir("chunking-snapshots");
  const auto data =
      Recorded("[study]\nname = \"c\"\nduration = 20.0\nsnapshot_every = 1\n[robot]\nkind = \"sphere\"\n", 300, d);
  ASSERT_TRUE(data.count("t") && data.count("snapshot_t") && data.count("controller/C") && data.count("model/b"));
  EXPECT_EQ(data.at("t").size(), 2000u);
  EXPECT_TRUE(SameBits(data.at("snapshot_t"), data.at("t")));
  EXPECT_EQ(data.at("controller/C").size(), 2000u * 9);
  EXPECT_EQ(data.at("model/b").size(), 2000u * 3);
  for (double v : data.at("controller/C")) ASSERT_TRUE(std::isfinite(v));
  // The controller adapts: consecutive snapshots differ (a chunk written twice or out of order
  // would repeat or jump; the first one, C₀, is followed by learning steps).
  const auto& c = data.at("controller/C");
  EXPECT_NE(c[0], c[9 * 1999]);
}

TEST(Chunking, ALearningRunStoresTheSameRowsWhateverItsChunks) {
  ExpectSameData(ReadAll(fs::path(HOMEO_SOURCE_DIR) / "studies/rl-doya-pendulum-quick.toml"), 256, "learning");
}

}  // namespace
}  // namespace homeo::engine
