// Spec parsing, validation messages and deterministic expansion.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "homeo/spec/schema.h"
#include "homeo/spec/spec.h"

using namespace homeo::engine;

namespace {

std::vector<Trial> ExpandText(const std::string& text, std::int64_t max_trials = 100000) {
  return Expand(ParseSpecText(text, "s.toml"), max_trials);
}

std::string ErrorOf(const std::string& text) {
  try {
    ExpandText(text);
  } catch (const SpecError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kBase = R"([study]
name = "t"
seed = 7
repetitions = 2
duration = 10.0
[robot]
kind = "toy1d"
[sweep.grid]
"controller.eps_c" = [0.1, 0.5]
"model.eps_a" = [0.0, 0.1, 0.2]
)";

}  // namespace

TEST(Expand, GridIsCartesianLastAxisFastestWithRepetitions) {
  const auto trials = ExpandText(kBase);
  ASSERT_EQ(trials.size(), 12u);
  EXPECT_EQ(std::get<double>(trials[0].params.at("controller.eps_c")), 0.1);
  EXPECT_EQ(std::get<double>(trials[0].params.at("model.eps_a")), 0.0);
  EXPECT_EQ(trials[1].repetition, 1);
  EXPECT_EQ(trials[1].point, 0);
  EXPECT_EQ(std::get<double>(trials[2].params.at("model.eps_a")), 0.1);
  EXPECT_EQ(std::get<double>(trials[6].params.at("controller.eps_c")), 0.5);
  std::set<std::string> keys;
  std::set<std::uint64_t> seeds;
  for (const auto& t : trials) {
    keys.insert(t.key);
    seeds.insert(t.seed);
    EXPECT_LT(t.seed, 1ULL << 63);
  }
  EXPECT_EQ(keys.size(), 12u);
  EXPECT_EQ(seeds.size(), 12u);
}

TEST(Expand, DefaultsAreResolvedIntoEveryTrial) {
  const auto t = ExpandText(kBase).front();
  EXPECT_EQ(std::get<std::string>(t.params.at("robot.kind")), "toy1d");
  EXPECT_EQ(std::get<double>(t.params.at("robot.alpha")), 1.0);
  EXPECT_EQ(std::get<double>(t.params.at("robot.noise")), 0.02);
  EXPECT_EQ(std::get<double>(t.params.at("controller.clip")), 0.05);
  EXPECT_EQ(std::get<double>(t.params.at("model.clip")), 0.1);
  EXPECT_EQ(std::get<double>(t.params.at("controller.c_init")), 1.0);
  EXPECT_EQ(std::get<bool>(t.params.at("controller.log_error")), false);
  EXPECT_EQ(t.params.count("robot.mass"), 0u);  // a pendulum key is not part of a toy1d trial
}

TEST(Expand, KeysDependOnContentNotOnOrderOrLayout) {
  const auto a = ExpandText(kBase);
  // Same points written differently: axes swapped, defaults written out, comments.
  const auto b = ExpandText(R"([study]
name = "other-name"   # the name is not part of a trial's identity
seed = 7
repetitions = 2
duration = 10.0
[robot]
kind = "toy1d"
alpha = 1.0
[sweep.grid]
"model.eps_a" = [0.0, 0.1, 0.2]
"controller.eps_c" = [0.1, 0.5]
)");
  std::set<std::string> ka, kb;
  for (const auto& t : a) ka.insert(t.key + std::to_string(t.seed));
  for (const auto& t : b) kb.insert(t.key + std::to_string(t.seed));
  EXPECT_EQ(ka, kb);
}

TEST(Expand, KeysChangeWithSeedDurationAndParameters) {
  const std::string base = kBase;
  const auto k0 = ExpandText(base).front().key;
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    s.replace(s.find(from), from.size(), to);
    return ExpandText(s).front().key;
  };
  EXPECT_NE(k0, replace("seed = 7", "seed = 8"));
  EXPECT_NE(k0, replace("duration = 10.0", "duration = 11.0"));
  EXPECT_NE(k0, replace("[0.1, 0.5]", "[0.11, 0.5]"));
  EXPECT_EQ(k0, replace("repetitions = 2", "repetitions = 5"));  // more repetitions keep old keys
}

TEST(Expand, ZipAdvancesTogetherAndVariantsHaveTheirOwnKeys) {
  const auto trials = ExpandText(R"([study]
name = "z"
duration = 1.0
[sweep.zip]
"controller.eps_c" = [0.1, 0.2, 0.3]
"model.eps_a" = [1.0, 2.0, 3.0]
[[sweep.variants]]
name = "toy"
set = { "robot.kind" = "toy1d" }
grid = { "robot.alpha" = [0.5, 1.0] }
[[sweep.variants]]
name = "pendulum"
set = { "robot.kind" = "pendulum", "robot.mass" = 2.0 }
)");
  ASSERT_EQ(trials.size(), 3u * 2u + 3u);
  for (const auto& t : trials)
    EXPECT_EQ(std::get<double>(t.params.at("model.eps_a")), 10.0 * std::get<double>(t.params.at("controller.eps_c")));
  EXPECT_EQ(std::get<std::string>(trials.back().params.at("robot.kind")), "pendulum");
  EXPECT_EQ(std::get<double>(trials.back().params.at("robot.mass")), 2.0);
  EXPECT_EQ(trials.back().point, 8);
}

TEST(Expand, RefusesTooManyTrials) {
  EXPECT_EQ(ErrorOf(std::string(kBase).replace(std::string(kBase).find("repetitions = 2"), 15, "repetitions = 100000")),
            "s.toml:8:2: sweep: expected at most 100000 trials (raise it with --max-trials), found "
            "600000");
}

// Every message: file:line:column, key path, what was expected, what was found.
TEST(SpecErrors, MessagesNameLocationKeyExpectedAndFound) {
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"toy1d\"\nalpah = 2.0\n"),
            "s.toml:5:1: robot.alpah: unknown parameter (did you mean \"robot.alpha\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"toy1d\"\nalpha = \"big\"\n"),
            "s.toml:5:9: robot.alpha: expected a number, found string \"big\"");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"toy1d\"\nalpha = 11.0\n"),
            "s.toml:5:9: robot.alpha: expected a value in [-10.0, 10.0], found float 11.0");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[controller]\neps_c = -0.1\n"),
            "s.toml:4:9: controller.eps_c: expected a value in [0.0, 100.0], found float -0.1");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\nduration = 10.0\nwarmup = 10.0\n"),
            "s.toml:4:10: study.warmup: expected a warm-up shorter than study.duration = 10.0, found 10.0");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[sweep.grid]\n\"model.eps_a\" = []\n"),
            "s.toml:4:17: model.eps_a: expected a non-empty list of values, found an empty list");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[sweep.grid]\n\"model.eps_b\" = [1.0]\n"),
            "s.toml:4:1: model.eps_b: unknown parameter (did you mean \"model.eps_a\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[sweep.grid]\n\"robot.wheels\" = [1]\n"),
            "s.toml:4:1: robot.wheels: unknown parameter");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\nseed = 1\n[robot]\nkind = \"pendulum\"\nalpha = 1.0\n"),
            "s.toml:6:1: robot.alpha: expected a key of robot.kind = \"pendulum\", found a key of "
            "robot.kind = \"toy1d\"");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"pendulumm\"\n"),
            "s.toml:4:8: robot.kind: expected one of \"toy1d\", \"pendulum\", \"rover\", \"sphere\", \"hexapod\", "
            "\"wentelteefje\", found string "
            "\"pendulumm\" (did you mean \"pendulum\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\nrepetitons = 2\n"),
            "s.toml:3:1: study.repetitons: unknown key (did you mean \"repetitions\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robto]\n"),
            "s.toml:3:2: robto: unknown section (did you mean \"robot\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\nduration = nan\n"),
            "s.toml:3:12: study.duration: expected a finite number, found float nan");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\nrepetitions = 1.5\n"),
            "s.toml:3:15: study.repetitions: expected an integer, found float 1.5");
  EXPECT_EQ(ErrorOf("[study]\nname = \"../x\"\n"),
            "s.toml:2:8: study.name: expected a name of letters, digits, '_', '-' and '.' (not "
            "starting with '.'), found string \"../x\"");
  EXPECT_EQ(ErrorOf("[study]\nseed = 1\n"), "s.toml:1:1: study.name: required key is missing");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[sweep.grid]\n\"model.eps_a\" = [0.1, 0.1]\n"),
            "s.toml:4:23: model.eps_a: duplicated sweep value 0.1");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[sweep.grid]\n\"study.seed\" = [1, 2]\n"),
            "s.toml:4:1: study.seed: study settings cannot be set or swept here; set them in [study]");
  const std::string syntax = ErrorOf("[study]\nname = \"x\n");
  EXPECT_EQ(syntax.rfind("s.toml:2:", 0), 0u) << syntax;
  EXPECT_NE(syntax.find("TOML syntax error"), std::string::npos) << syntax;
}

TEST(SpecErrors, LearningRateZeroIsValid) {
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[controller]\neps_c = 0\n[model]\neps_a = 0.0\n"), "(no error)");
}

TEST(SpecErrors, UnreadableFile) {
  try {
    ParseSpecFile("/nonexistent/spec.toml");
    FAIL();
  } catch (const SpecError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/nonexistent/spec.toml:1:1: cannot read the spec file (No such file or directory)");
  }
}

TEST(Docs, SpecReferenceIsUpToDate) {
  std::ifstream in(std::string(HOMEO_SOURCE_DIR) + "/docs/spec.md");
  ASSERT_TRUE(in) << "docs/spec.md missing";
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), SpecReferenceMarkdown())
      << "docs/spec.md is stale: regenerate with build/bin/homeo spec-doc > docs/spec.md";
}

TEST(Docs, EveryStudyInTheRepositoryParses) {
  int studies = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(HOMEO_SOURCE_DIR) + "/studies")) {
    if (e.path().extension() != ".toml") continue;
    ++studies;
    try {
      const auto spec = ParseSpecFile(e.path().string());
      EXPECT_GT(Expand(spec).size(), 0u) << e.path();
    } catch (const std::exception& ex) {
      ADD_FAILURE() << e.path() << ": " << ex.what();
    }
  }
  EXPECT_GE(studies, 30);
}

TEST(Expand, HugeSweepsAreRefusedWithoutOverflow) {
  std::string text = "[study]\nname = \"h\"\nrepetitions = 100000\n[sweep.grid]\n";
  for (const char* path :
       {"controller.eps_c", "controller.c_init", "controller.h_init", "model.eps_a", "model.a_init"}) {
    text += std::string("\"") + path + "\" = [";
    for (int i = 0; i < 700; ++i) text += (i ? ", " : "") + std::to_string(i / 1000.0);
    text += "]\n";
  }
  EXPECT_EQ(ErrorOf(text),
            "s.toml:4:2: sweep: expected at most 100000 trials (raise it with --max-trials), found "
            "more than 9.2e18");
}

// Trial keys hash ValueText: these texts must never change (a change re-runs every trial).
TEST(Spec, ValueTextOfRealsIsPinned) {
  const std::vector<std::pair<double, std::string>> cases = {
      {0.1, "0.1"},
      {0.30000000000000004, "0.30000000000000004"},
      {1e-4, "0.0001"},
      {1e-5, "1e-05"},
      {1e-6, "1e-06"},
      {100000.0, "100000.0"},
      {1e15, "1e+15"},
      {1234567890123456.0, "1234567890123456.0"},
      {5.9604644775390625e-08, "5.9604644775390625e-08"},  // 2^-24, an exact decimal tie
      {-0.0, "-0.0"},
      {2.5e20, "2.5e+20"},
  };
  for (const auto& [v, text] : cases) EXPECT_EQ(ValueText(Value{v}), text) << v;
}
