// The arena's terrain keys in specs (docs/robots.md#arena-and-terrain): robot.terrain.kind is a
// choice the parser checks, a sweep over it binds both terrains, and the box terrain's
// playground gives the thesis's 10×10 coverage grid.

#include <gtest/gtest.h>

#include "homeo/core/rng.h"
#include "homeo/robots/physics.h"
#include "homeo/spec/schema.h"
#include "homeo/spec/spec.h"
#include "util.h"

using namespace homeo::engine;
using namespace homeo_test;

namespace {
std::string ErrorOf(const std::string& text) {
  try {
    Expand(ParseSpecText(text, "s.toml"));
  } catch (const SpecError& e) {
    return e.what();
  }
  return "(no error)";
}
}  // namespace

TEST(TerrainSpec, TheTerrainKindIsOneOfItsChoices) {
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"rover\"\nterrain.kind = \"box\"\n"),
            "s.toml:5:16: robot.terrain.kind: expected one of \"bumps\", \"boxes\", found string \"box\" (did you "
            "mean \"boxes\"?)");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"sphere\"\nterrain.kind = 2\n"),
            "s.toml:5:16: robot.terrain.kind: expected one of \"bumps\", \"boxes\", found integer 2");
  EXPECT_EQ(ErrorOf("[study]\nname = \"x\"\n[robot]\nkind = \"rover\"\n[sweep.grid]\n"
                    "\"robot.terrain.kind\" = [\"bumps\", \"hills\"]\n"),
            "s.toml:6:34: robot.terrain.kind: expected one of \"bumps\", \"boxes\", found string \"hills\"");
  const FieldDef* f = GetSchema()->Field("robot.terrain.kind", "hexapod");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->type, FieldType::kChoice);
  EXPECT_EQ(std::get<std::string>(f->default_value), "bumps");
  EXPECT_NE(SpecReferenceMarkdown().find("| `robot.terrain.kind` | string | `\"bumps\"` | `\"bumps\"`, `\"boxes\"` |"),
            std::string::npos);
}

TEST(TerrainSpec, ASweepOverTheTerrainBindsBothKinds) {
  homeo::robots::PrepareThreadForPhysics();
  const auto trials = Expand(ParseSpecText(R"([study]
name = "t"
[robot]
kind = "rover"
terrain.arena_size = 20.0
terrain.difficulty = 1.0
[sweep.grid]
"robot.terrain.kind" = ["bumps", "boxes"]
)",
                                           "s.toml"));
  ASSERT_EQ(trials.size(), 2u);
  EXPECT_EQ(std::get<std::string>(trials[0].params.at("robot.terrain.kind")), "bumps");
  EXPECT_EQ(std::get<std::string>(trials[1].params.at("robot.terrain.kind")), "boxes");
  EXPECT_NE(trials[0].key, trials[1].key);
  for (const auto& t : trials) {
    const auto grid = t.config.robot->Coverage();
    ASSERT_TRUE(grid.has_value());
    EXPECT_EQ(grid->cells, 10);  // 2 m cells over the 20 m playground
    EXPECT_EQ(grid->half, 10.0);
    homeo::Rng rng(1);
    EXPECT_NE(t.config.robot->MakeWorld(rng), nullptr);
  }
  // Keys of robots outside the arena do not see the terrain's keys.
  const auto toy = Expand(ParseSpecText("[study]\nname = \"t\"\n[robot]\nkind = \"toy1d\"\n", "s.toml"));
  EXPECT_EQ(toy.front().params.count("robot.terrain.kind"), 0u);
}

// The shipped quick study of the box terrain runs: every trial done, each rover has entered some
// of the 100 cells. A start partly on a box fails its trial with the world's message.
TEST(TerrainSpec, TheShippedBoxStudyRuns) {
  const fs::path d = TempDir("boxes");
  const auto r =
      Homeo("run " + std::string(HOMEO_SOURCE_DIR) + "/studies/rover-boxes-quick.toml --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path db = d / "run" / "results.sqlite";
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE status = 'done'"), 6);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM results WHERE \"robot.terrain.kind\" = 'boxes' AND coverage > 0"), 6);
  const auto rows = Sql(db, "SELECT DISTINCT \"robot.terrain.difficulty\" FROM results ORDER BY 1");
  EXPECT_EQ(rows, (Rows{{"0"}, {"0.5"}, {"1"}}));

  Write(d / "bad.toml", R"([study]
name = "bad"
duration = 1.0
warmup = 0.0
[robot]
kind = "rover"
terrain.kind = "boxes"
terrain.arena_size = 20.0
terrain.difficulty = 1.0
x0 = 1.0
y0 = 1.5
)");
  const auto b = Homeo("run " + (d / "bad.toml").string() + " --out " + (d / "bad").string());
  EXPECT_EQ(b.code, 3) << b.output;
  const auto err = Sql(d / "bad" / "results.sqlite", "SELECT error FROM results");
  ASSERT_EQ(err.size(), 1u);
  EXPECT_NE(err[0][0].find("rover start (1.000000, 1.500000) lies partly on the terrain box at (1.500000, 1.500000)"),
            std::string::npos)
      << err[0][0];
  fs::remove_all(d);
}
