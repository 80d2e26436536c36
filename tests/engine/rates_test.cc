// Cost estimates from step rates (homeo/run/rates.h, docs/performance.md "Cost estimates"):
// the calibration file, the fallbacks, the study estimate and `homeo plan`'s line.

#include <gtest/gtest.h>

#include <cstdlib>

#include "homeo/core/build_info.h"
#include "homeo/run/rates.h"
#include "homeo/run/shard.h"
#include "util.h"

using namespace homeo_test;
namespace eng = homeo::engine;

namespace {

eng::RateTable Sample() {
  eng::RateTable t;
  t.source = "test";
  t.measured = "2026-01-01T00:00:00Z";
  t.host = "testhost";
  t.homeo = "test";
  t.model_version = homeo::ModelVersion();
  t.cores = 4;
  t.parallel_efficiency = 0.8;
  t.rates = {{"toy1d/homeokinetic/linear", 1000.0}, {"toy1d/homeokinetic/lwr", 10.0}};
  return t;
}

std::vector<eng::Trial> Trials(const std::string& extra) {
  const eng::Spec spec = eng::ParseSpecText(
      "[study]\nname = \"r\"\nduration = 10.0\nrepetitions = 2\n[robot]\nkind = \"toy1d\"\n" + extra, "<test>");
  return eng::Expand(spec);
}

TEST(Rates, SavedRatesLoadBackAndAnswerByKind) {
  const fs::path d = TempDir("rates-roundtrip");
  eng::SaveRates(Sample(), d / "sub" / "rates.toml");
  const eng::RateTable t = eng::LoadRates(d / "sub" / "rates.toml");
  EXPECT_TRUE(t.Calibrated());
  EXPECT_EQ(t.host, "testhost");
  EXPECT_EQ(t.cores, 4);
  EXPECT_DOUBLE_EQ(t.parallel_efficiency, 0.8);
  EXPECT_DOUBLE_EQ(t.Rate("toy1d", "homeokinetic", "linear"), 1000.0);
  EXPECT_DOUBLE_EQ(t.Rate("toy1d", "homeokinetic", "lwr"), 10.0);
  // a model not measured: the measured linear rate, slowed by the nominal model factor
  EXPECT_LT(t.Rate("toy1d", "homeokinetic", "rtrl"), 1000.0);
  EXPECT_GT(t.Rate("toy1d", "homeokinetic", "rtrl"), 10.0);
  // a robot not measured: the nominal table's
  EXPECT_DOUBLE_EQ(t.Rate("rover", "homeokinetic", "linear"),
                   eng::NominalRates().Rate("rover", "homeokinetic", "linear"));
  fs::remove_all(d);
}

TEST(Rates, MalformedFilesAreRefusedWithTheirFault) {
  const fs::path d = TempDir("rates-bad");
  Write(d / "a.toml", "[rates]\n\"toy1d/homeokinetic/linear\" = 5.0\n");
  Write(d / "b.toml", "[calibration]\n[rates]\n\"toy1d/homeokinetic/linear\" = -5.0\n");
  Write(d / "c.toml", "[calibration]\n[rates]\n\"toy1d/homeokinetic/linear\" = \"fast\"\n");
  Write(d / "e.toml", "[calibration\n");
  for (const char* f : {"a.toml", "b.toml", "c.toml", "e.toml"}) {
    SCOPED_TRACE(f);
    EXPECT_THROW(eng::LoadRates(d / f), eng::BadInput);
  }
  // plan says so and stops with the bad-input exit code
  Write(d / "s.toml", "[study]\nname = \"r\"\nduration = 1.0\n[robot]\nkind = \"toy1d\"\n");
  ::setenv("HOMEO_RATES", (d / "b.toml").c_str(), 1);
  const auto bad = Homeo("plan " + (d / "s.toml").string());
  ::unsetenv("HOMEO_RATES");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("b.toml"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("positive"), std::string::npos) << bad.output;
  fs::remove_all(d);
}

TEST(Rates, AStudyEstimateAddsItsTrialsAndSpreadsThemOverThreads) {
  const eng::RateTable t = Sample();
  const auto trials = Trials("[sweep.grid]\n\"model.kind\" = [\"linear\", \"lwr\"]\n");
  ASSERT_EQ(trials.size(), 4u);
  eng::StudySettings st;
  st.duration = 10.0;  // 1000 control steps
  // 2 linear trials of 1 s, 2 lwr trials of 100 s
  const eng::CostEstimate one = eng::EstimateCost(trials, st, t, 1);
  EXPECT_NEAR(one.core_seconds, 202.0, 1e-9);
  EXPECT_NEAR(one.longest, 100.0, 1e-9);
  EXPECT_NEAR(one.wall_seconds, 202.0, 1e-9);
  const eng::CostEstimate two = eng::EstimateCost(trials, st, t, 2);
  EXPECT_NEAR(two.wall_seconds, 202.0 / (2 * 0.8), 1e-9);
  const eng::CostEstimate many = eng::EstimateCost(trials, st, t, 64);
  EXPECT_NEAR(many.wall_seconds, 100.0, 1e-9);  // never below the longest trial
}

TEST(Rates, ACalibrationOfOtherCodeIsNotUsed) {
  const fs::path d = TempDir("rates-stale");
  eng::RateTable t = Sample();
  eng::SaveRates(t, d / "now.toml");
  t.model_version = "homeo-model-0";
  eng::SaveRates(t, d / "old.toml");
  ::setenv("HOMEO_RATES", (d / "now.toml").c_str(), 1);
  EXPECT_TRUE(eng::LocalRates().Calibrated());
  ::setenv("HOMEO_RATES", (d / "old.toml").c_str(), 1);
  EXPECT_FALSE(eng::LocalRates().Calibrated());
  ::setenv("HOMEO_RATES", (d / "missing.toml").c_str(), 1);
  EXPECT_FALSE(eng::LocalRates().Calibrated());
  ::unsetenv("HOMEO_RATES");
  fs::remove_all(d);
}

TEST(Rates, PlanPrintsTheEstimateFromTheCalibration) {
  const fs::path d = TempDir("rates-plan");
  eng::SaveRates(Sample(), d / "rates.toml");
  Write(d / "s.toml",
        "[study]\nname = \"r\"\nduration = 36.0\nrepetitions = 100\n[robot]\nkind = \"toy1d\"\n");  // 100 × 3.6 s
  ::setenv("HOMEO_RATES", (d / "rates.toml").c_str(), 1);
  const auto r = Homeo("plan " + (d / "s.toml").string() + " --threads 1");
  ::unsetenv("HOMEO_RATES");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("estimated cost: 6.0 core-minutes, about 6m00s on 1 thread (rates measured "
                          "2026-01-01T00:00:00Z on testhost"),
            std::string::npos)
      << r.output;
  fs::remove_all(d);
}

// A trial shorter than one chunk is stored in chunks of its own length: its file is sized by its
// rows (100 rows of a toy trial: 11 KiB, where 4096-row chunks and the HDF5 1.8 format made it 131 KB).
TEST(Rates, AShortTrialsFileIsSizedByItsRows) {
  const fs::path d = TempDir("small-files");
  Write(d / "s.toml", "[study]\nname = \"small\"\nduration = 1.0\nrecord_every = 1\n[robot]\nkind = \"toy1d\"\n");
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto files = Sql(d / "run" / "results.sqlite", "SELECT trajectory, trajectory_rows FROM trials");
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0][1], "100");
  const auto bytes = fs::file_size(d / "run" / files[0][0]);
  EXPECT_LT(bytes, 16u * 1024) << bytes;  // seen: 11 KiB
  fs::remove_all(d);
}

}  // namespace
