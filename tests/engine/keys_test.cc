// Trial keys that survive new options (docs/storage.md "Trial identity and seeds"): a parameter at
// its default does not enter the key, so a field added to a kind with a default changes no key and
// no seed; run directories of version-1 keys keep theirs; merge refuses a mix of versions.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <limits>

#include "homeo/core/build_info.h"
#include "homeo/kinds/registry.h"
#include "homeo/run/shard.h"
#include "homeo/run/run_dir.h"
#include "homeo/spec/schema.h"
#include "homeo/spec/spec.h"
#include "util.h"

using namespace homeo;
using namespace homeo::engine;
using namespace homeo_test;

namespace {

// A robot kind as it is "today", and the same kind after a release added a field to it.
struct BeamParams {
  double stiffness = 4.0;
  double damping = 0.5;
  double mass = 1.0;          // added "later" (only the second version visits it)
  std::string mode = "free";  // added "later"
};

class BeamWorld final : public robots::World {
 public:
  int SensorCount() const override { return 1; }
  int MotorCount() const override { return 1; }
  void Sense(Eigen::VectorXd& x) override { x[0] = 0; }
  void Act(const Eigen::VectorXd&) override {}
  std::vector<robots::StateGroup> StateGroups() const override { return {}; }
  void State(Eigen::VectorXd&) const override {}
  std::optional<robots::WorldFault> Check() const override { return std::nullopt; }
};

template <class P>
class BeamOf final : public RobotConfigOf<P> {
 public:
  explicit BeamOf(P p) : RobotConfigOf<P>(std::move(p)) {}
  std::unique_ptr<robots::World> MakeWorld(Rng&) const override { return std::make_unique<BeamWorld>(); }
  std::vector<MetricDef> Metrics() const override { return {}; }
};

/// The later version with another default damping (a behaviour change).
struct ShiftedBeamParams : BeamParams {
  ShiftedBeamParams() { damping = 0.7; }
};

RobotKind BeamToday() {
  return MakeKind<RobotKind, BeamOf<BeamParams>>("robot", "beam", [](auto& v, auto& p) {
    v.Real("stiffness", p.stiffness, 0, 100, "1/s²", "spring constant");
    v.Real("damping", p.damping, 0, 10, "1/s", "damping");
  });
}
template <class P = BeamParams>
RobotKind BeamLater() {
  return MakeKind<RobotKind, BeamOf<P>>("robot", "beam", [](auto& v, auto& p) {
    v.Real("stiffness", p.stiffness, 0, 100, "1/s²", "spring constant");
    v.Real("damping", p.damping, 0, 10, "1/s", "damping");
    v.Real("mass", p.mass, 0.1, 10, "kg", "added later, default keeps the old behaviour");
    v.Choice("mode", p.mode, {"free", "clamped"}, "added later");
  });
}

const char* kBeamStudy = R"([study]
name = "beam"
seed = 7
repetitions = 2
duration = 1.0
[robot]
kind = "beam"
[sweep.grid]
"robot.stiffness" = [1.0, 4.0, 9.0]
"robot.damping" = [0.5, 2.0]
)";

std::vector<std::pair<std::string, std::uint64_t>> KeysAndSeeds(const std::string& text,
                                                                int key_version = kKeyVersion) {
  std::vector<std::pair<std::string, std::uint64_t>> out;
  for (const auto& t : Expand(ParseSpecText(text, "s.toml"), 100000, key_version)) out.emplace_back(t.key, t.seed);
  return out;
}

}  // namespace

TEST(TrialKeys, NewFieldWithDefaultChangesNoKeyOrSeed) {
  std::vector<std::pair<std::string, std::uint64_t>> today, v1_today;
  {
    const KindRegistration r = RegisterRobotKind(BeamToday());
    today = KeysAndSeeds(kBeamStudy);
    v1_today = KeysAndSeeds(kBeamStudy, 1);
  }
  ASSERT_EQ(today.size(), 12u);
  const KindRegistration r = RegisterRobotKind(BeamLater());
  ASSERT_NE(GetSchema()->Field("robot.mass", "beam"), nullptr);
  // Every key and seed of version 2 stays; version 1 (defaults in the key) re-keys them all.
  EXPECT_EQ(KeysAndSeeds(kBeamStudy), today);
  const auto v1_later = KeysAndSeeds(kBeamStudy, 1);
  for (std::size_t i = 0; i < today.size(); ++i) EXPECT_NE(v1_later[i].first, v1_today[i].first) << i;
  // The new fields written at their defaults are the same trials; off their defaults, new ones.
  EXPECT_EQ(KeysAndSeeds(std::string(kBeamStudy)
                             .replace(std::string(kBeamStudy).find("[sweep.grid]"), 12,
                                      "mass = 1.0\nmode = \"free\"\n[sweep.grid]")),
            today);
  const auto heavier = KeysAndSeeds(
      std::string(kBeamStudy).replace(std::string(kBeamStudy).find("[sweep.grid]"), 12, "mass = 2.0\n[sweep.grid]"));
  for (std::size_t i = 0; i < today.size(); ++i) {
    EXPECT_NE(heavier[i].first, today[i].first) << i;
    EXPECT_NE(heavier[i].second, today[i].second) << i;
  }
}

TEST(TrialKeys, ChangingADefaultChangesTheKeysOfTrialsAtIt) {
  std::vector<std::pair<std::string, std::uint64_t>> before;
  {
    const KindRegistration r = RegisterRobotKind(BeamLater());
    before = KeysAndSeeds(kBeamStudy);
  }
  const KindRegistration r = RegisterRobotKind(BeamLater<ShiftedBeamParams>());
  const auto after = KeysAndSeeds(kBeamStudy);
  // Without KeyedAt, points written with damping 0.5 now differ from the default (0.7): it enters
  // their keys although they behave as before. Points at 2.0 keep theirs. (The next test declares
  // the old default, as a changed default must.)
  const auto trials = Expand(ParseSpecText(kBeamStudy, "s.toml"));
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const bool at_old_default = std::get<double>(trials[i].params.at("robot.damping")) == 0.5;
    EXPECT_EQ(after[i].first != before[i].first, at_old_default) << i;
  }
}

/// The later version again, its default damping changed and declared (KeyedAt) as it was.
RobotKind BeamShiftedAndKeyedAtTheOld() {
  return MakeKind<RobotKind, BeamOf<ShiftedBeamParams>>("robot", "beam", [](auto& v, auto& p) {
    v.Real("stiffness", p.stiffness, 0, 100, "1/s²", "spring constant");
    v.Real("damping", p.damping, 0, 10, "1/s", "damping (0.5 until a later release)");
    v.KeyedAt("damping", Value{0.5});
    v.Real("mass", p.mass, 0.1, 10, "kg", "added later, default keeps the old behaviour");
    v.Choice("mode", p.mode, {"free", "clamped"}, "added later");
  });
}

// A changed default declared with the value it had (FieldDef::key_default, docs/storage.md): the
// trials whose behaviour is unchanged keep their keys and seeds, whether they wrote the old
// default, another value or a new field; those at the new default, and only those, are new trials.
TEST(TrialKeys, AChangedDefaultDeclaredWithItsOldValueReKeysOnlyTheTrialsItChanges) {
  const std::string unswept = "[study]\nname = \"beam\"\nseed = 7\nduration = 1.0\n[robot]\nkind = \"beam\"\n";
  std::vector<std::pair<std::string, std::uint64_t>> before, before_unswept, before_07;
  {
    const KindRegistration r = RegisterRobotKind(BeamLater());
    before = KeysAndSeeds(kBeamStudy);
    before_unswept = KeysAndSeeds(unswept);
    before_07 = KeysAndSeeds(unswept + "damping = 0.7\n");
  }
  const KindRegistration r = RegisterRobotKind(BeamShiftedAndKeyedAtTheOld());
  const FieldDef* f = GetSchema()->Field("robot.damping", "beam");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(std::get<double>(f->default_value), 0.7);
  ASSERT_TRUE(f->key_default.has_value());
  // The sweep writes damping 0.5 and 2.0: both behave as before, so every key and seed stays.
  EXPECT_EQ(KeysAndSeeds(kBeamStudy), before);
  // Damping 0.5 written out is the study of before that left it out.
  EXPECT_EQ(KeysAndSeeds(unswept + "damping = 0.5\n"), before_unswept);
  // Left out, damping is now 0.7: a new trial, the one that wrote 0.7 before.
  const auto now_unswept = KeysAndSeeds(unswept);
  EXPECT_NE(now_unswept, before_unswept);
  EXPECT_EQ(now_unswept, before_07);
  EXPECT_EQ(KeysAndSeeds(unswept + "damping = 0.7\n"), before_07);
  // The canonical text names the new default, which is not the one keys compare with.
  const Spec spec = ParseSpecText(unswept, "s.toml");
  EXPECT_NE(CanonicalPoint(spec, Expand(spec)[0].params).find("robot.damping=0.7\n"), std::string::npos);
}

// The actor-critic's exploration noise changed its default on 2026-12-25 (white noise at 1 s to a
// fresh N(0,1) each RL step, docs/rl.md): a spec that wrote either reading keeps its keys.
TEST(TrialKeys, TheActorCriticNoiseDefaultKeepsTheKeysOfSpecsThatWroteTheirNoise) {
  const std::string base =
      "[study]\nname = \"ac\"\n[robot]\nkind = \"pendulum\"\n[controller]\nkind = \"actor_critic\"\n";
  const auto canon = [&](const std::string& extra) {
    const Spec spec = ParseSpecText(base + extra + "[task]\nkind = \"swing_up\"\n", "s.toml");
    return CanonicalPoint(spec, Expand(spec)[0].params);
  };
  // Written as the old default: nothing of the noise enters the key, as before the change.
  EXPECT_EQ(canon("noise = \"white\"\nnoise_tau = 1.0\n").find("noise"), std::string::npos);
  // Written as the studies wrote the settled reading: both enter, as they did.
  const std::string settled = canon("noise = \"per_step\"\nnoise_tau = 0.02\n");
  EXPECT_NE(settled.find("controller.noise=\"per_step\"\n"), std::string::npos);
  EXPECT_NE(settled.find("controller.noise_tau=0.02\n"), std::string::npos);
  // Left out: today's default (τ_n 0: the RL step) is not the old one, so it enters the key.
  const std::string left_out = canon("");
  EXPECT_NE(left_out.find("controller.noise=\"per_step\"\n"), std::string::npos);
  EXPECT_NE(left_out.find("controller.noise_tau=0.0\n"), std::string::npos);
}

TEST(TrialKeys, ADefaultWrittenOutIsTheSameTrialAndTheCanonicalTextLeavesDefaultsOut) {
  const std::string plain = "[study]\nname = \"p\"\n[robot]\nkind = \"pendulum\"\n";
  const std::string explicit_defaults =
      "[study]\nname = \"p\"\nseed = 1\nrecord_every = 1\n[robot]\nkind = \"pendulum\"\nsensor_noise = 0.1\n"
      "[controller]\nkind = \"homeokinetic\"\n";
  EXPECT_EQ(KeysAndSeeds(plain), KeysAndSeeds(explicit_defaults));
  const Spec spec = ParseSpecText(
      "[study]\nname = \"p\"\nduration = 5.0\n[robot]\nkind = \"pendulum\"\nsensor_noise = 0.2\n", "s.toml");
  const auto trials = Expand(spec);
  ASSERT_EQ(trials.size(), 1u);
  EXPECT_GT(trials[0].params.size(), 10u);  // the resolved parameters keep every default
  EXPECT_EQ(CanonicalPoint(spec, trials[0].params),
            "keys=2\nstudy.duration=5.0\nversion=" + std::string(homeo::ModelVersion()) +
                "\nrobot.kind=\"pendulum\"\nrobot.sensor_noise=0.2\n");
}

// Version 1 is frozen: the quickstart's first trial keeps the key and seed it had before version 2
// (tests/engine/golden/quickstart.plan at commit a4dbf2f, the last of version-1 keys).
TEST(TrialKeys, VersionOneKeysAreThoseOfBefore) {
  const auto v1 = Expand(ParseSpecFile(std::string(HOMEO_SOURCE_DIR) + "/studies/quickstart.toml"), 100000, 1);
  ASSERT_EQ(v1.size(), 36u);
  EXPECT_EQ(v1[0].key, "059cde6069e54db6");
  EXPECT_EQ(v1[0].seed, 1825085973500414866ULL);
  EXPECT_EQ(v1[1].key, "4dd73dc3be05bf3a");
  EXPECT_EQ(v1[35].repetition, 1);
  EXPECT_NE(Expand(ParseSpecFile(std::string(HOMEO_SOURCE_DIR) + "/studies/quickstart.toml"))[0].key, v1[0].key);
}

namespace {

const char* kToyStudy = R"([study]
name = "toy"
seed = 3
repetitions = 2
duration = 2.0
[robot]
kind = "toy1d"
[sweep.grid]
"controller.eps_c" = [0.05, 0.1, 0.2]
)";

/// A run directory as a homeo of version-1 keys left it: the plan registered with version-1 keys
/// and seeds, no `key_version` in meta, `done` trials for the first `done` keys run by this homeo.
void MakeVersionOneDir(const fs::path& spec_file, const fs::path& dir, const std::optional<Shard>& shard = {}) {
  const Spec spec = ParseSpecFile(spec_file.string());
  auto plan = Expand(spec, 100000, 1);
  if (shard) KeepShard(plan, spec.study, *shard, {});
  {
    RunDir d = RunDir::OpenForWriting(dir, spec);
    d.Reconcile(spec, plan, shard, {}, 1);
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "results.sqlite").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "DELETE FROM meta WHERE name = 'key_version'", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
}

}  // namespace

TEST(TrialKeys, AVersionOneDirectoryResumesWithItsOwnKeysAndSeeds) {
  const fs::path d = TempDir("keys-v1");
  Write(d / "s.toml", kToyStudy);
  MakeVersionOneDir(d / "s.toml", d / "old");
  const auto v1 = Expand(ParseSpecFile((d / "s.toml").string()), 100000, 1);
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "old").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("holds trial keys of version 1"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("trials added"), std::string::npos) << r.output;
  Rows want;
  for (const auto& t : v1) want.push_back({t.key, std::to_string(t.seed), "done"});
  std::sort(want.begin(), want.end());
  EXPECT_EQ(Sql(d / "old" / "results.sqlite", "SELECT key, seed, status FROM trials ORDER BY key"), want);
  EXPECT_EQ(Sql(d / "old" / "results.sqlite", "SELECT value FROM meta WHERE name = 'key_version'"), (Rows{{"1"}}));
  // A new directory gets version 2; the same trials have other keys there.
  const auto fresh = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "new").string() + " -q");
  ASSERT_EQ(fresh.code, 0) << fresh.output;
  EXPECT_EQ(Sql(d / "new" / "results.sqlite", "SELECT value FROM meta WHERE name = 'key_version'"), (Rows{{"2"}}));
  EXPECT_NE(Sql(d / "new" / "results.sqlite", "SELECT key FROM trials ORDER BY key"),
            Sql(d / "old" / "results.sqlite", "SELECT key FROM trials ORDER BY key"));
  // The report of the old directory finds its trials by their version-1 keys.
  const auto rep = Homeo("report " + (d / "old").string() + " -q");
  EXPECT_EQ(rep.code, 0) << rep.output;
}

TEST(TrialKeys, MergeRefusesShardsOfDifferentKeyVersions) {
  const fs::path d = TempDir("keys-merge");
  Write(d / "s.toml", kToyStudy);
  MakeVersionOneDir(d / "s.toml", d / "a", Shard{0, 2});
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " --shard 0/2 --out " + (d / "a").string() + " -q").code, 0);
  const auto b = Homeo("run " + (d / "s.toml").string() + " --shard 1/2 --out " + (d / "b").string() + " -q");
  ASSERT_EQ(b.code, 0) << b.output;
  const auto m = Homeo("merge " + (d / "m").string() + " " + (d / "a").string() + " " + (d / "b").string());
  EXPECT_EQ(m.code, 2) << m.output;
  EXPECT_NE(m.output.find("trial keys of version"), std::string::npos) << m.output;
  EXPECT_FALSE(fs::exists(d / "m" / "results.sqlite"));
  // Two version-2 shards merge.
  ASSERT_EQ(Homeo("run " + (d / "s.toml").string() + " --shard 0/2 --out " + (d / "a2").string() + " -q").code, 0);
  const auto ok = Homeo("merge " + (d / "m2").string() + " " + (d / "a2").string() + " " + (d / "b").string());
  EXPECT_EQ(ok.code, 0) << ok.output;
  EXPECT_EQ(Sql(d / "m2" / "results.sqlite", "SELECT value FROM meta WHERE name = 'key_version'"), (Rows{{"2"}}));
  EXPECT_EQ(Count(d / "m2" / "results.sqlite", "SELECT count(*) FROM trials WHERE status = 'done'"), 6);
}

// A run killed while its database was first being made leaves a results.sqlite without a schema:
// the next run reads it as a directory without trials (this homeo's key version) and goes on.
TEST(TrialKeys, ADatabaseWithoutItsSchemaYetIsADirectoryWithoutTrials) {
  const fs::path d = TempDir("keys-no-schema");
  Write(d / "s.toml", kToyStudy);
  fs::create_directories(d / "run");
  Write(d / "run" / "results.sqlite", "");  // an SQLite file with no tables
  const auto r = Homeo("run " + (d / "s.toml").string() + " --out " + (d / "run").string() + " -q");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Sql(d / "run" / "results.sqlite", "SELECT value FROM meta WHERE name = 'key_version'"), (Rows{{"2"}}));
}
