// From results to answers: `homeo query` (read-only), `homeo pareto` and `homeo report` on the
// golden small study tests/engine/golden/report-small.toml, run once per test process.

#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <set>

#include "homeo/report/report.h"
#include "util.h"

using namespace homeo_test;

namespace {

const fs::path kGolden = fs::path(HOMEO_SOURCE_DIR) / "tests/engine/golden";

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

class Golden : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(TempDir("golden_report"));
    const auto r = Homeo("run " + (kGolden / "report-small.toml").string() + " -q --out " + Run().string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path Run() { return *root_ / "run"; }
  static fs::path* root_;
};
fs::path* Golden::root_ = nullptr;

/// Means per point of the rover's homeokinetic trials, computed here with SQL only.
std::map<std::string, std::pair<double, double>> RoverMeans(const fs::path& db) {
  std::map<std::string, std::pair<double, double>> out;
  for (const auto& r :
       Sql(db,
           "SELECT \"controller.eps_c\" || ',' || \"model.eps_a\" || ',' || \"robot.terrain.difficulty\", "
           "avg(coverage), avg(pred_error) FROM results WHERE status = 'done' AND coverage IS NOT NULL "
           "AND pred_error IS NOT NULL GROUP BY 1"))
    out[r[0]] = {std::stod(r[1]), std::stod(r[2])};
  return out;
}

}  // namespace

// --- query -------------------------------------------------------------------------------------

TEST_F(Golden, QueryRefusesEveryWriteBeforeRunningItAndChangesNothing) {
  const fs::path db = Run() / "results.sqlite";
  const std::string before = ReadFile(db);
  const std::string dump = "SELECT count(*), sum(length(key)) FROM trials";
  const auto counts = Sql(db, dump);
  const std::string extra = (*root_ / "extra.sqlite").string();
  for (const std::string& sql : std::vector<std::string>{
           "DELETE FROM trials", "UPDATE trials SET status = 'pending'", "INSERT INTO meta VALUES ('x', 'y')",
           "DROP VIEW results", "CREATE TABLE t(x)", "PRAGMA user_version = 7", "VACUUM INTO '" + extra + "'",
           "REPLACE INTO meta VALUES ('schema_version', '9')"}) {
    const auto r = Homeo("query " + Run().string() + " \"" + sql + "\"");
    EXPECT_EQ(r.code, 2) << sql;
    EXPECT_EQ(r.output, "error: query: the connection is read-only and this statement would write: " + sql + "\n");
  }
  // A following statement counts even when it does not compile.
  const auto garbage = Homeo("query " + Run().string() + " \"SELECT 1; garbage\"");
  EXPECT_EQ(garbage.code, 2);
  EXPECT_EQ(garbage.output, "error: query: one statement at a time: \"garbage\" follows the first\n");
  // An error while the statement runs is the statement's fault too (exit 2, not a storage error).
  const auto json = Homeo("query " + Run().string() + " \"SELECT json('x')\"");
  EXPECT_EQ(json.code, 2);
  EXPECT_EQ(json.output, "error: query: SQLite: malformed JSON\n");
  const auto multi = Homeo("query " + Run().string() + " \"SELECT 1; DELETE FROM trials\"");
  EXPECT_EQ(multi.code, 2);
  EXPECT_EQ(multi.output, "error: query: one statement at a time: \"DELETE FROM trials\" follows the first\n");
  const auto empty = Homeo("query " + Run().string() + " \"  -- nothing\"");
  EXPECT_EQ(empty.code, 2);
  EXPECT_EQ(empty.output, "error: query: no SQL statement in \"  -- nothing\"\n");
  // A trailing semicolon and comment are one statement.
  const auto ok = Homeo("query " + Run().string() + " \"SELECT count(*) FROM results; -- all\" --format csv");
  EXPECT_EQ(ok.code, 0) << ok.output;
  EXPECT_EQ(ok.output, "count(*)\n36\n");
  EXPECT_FALSE(fs::exists(extra));
  EXPECT_EQ(Sql(db, dump), counts);
  EXPECT_EQ(ReadFile(db), before);
}

TEST_F(Golden, SchemaDocEveryExampleQueryRuns) {
  ASSERT_EQ(Homeo("pareto " + Run().string() + " --max coverage --min pred_error --by model.kind --name fronts").code,
            0);
  const std::string doc = ReadFile(fs::path(HOMEO_SOURCE_DIR) / "docs/schema.md");
  const auto thesis = doc.find("## The thesis's questions in SQL");
  ASSERT_NE(thesis, std::string::npos);
  std::size_t pos = 0;
  int statements = 0, thesis_statements = 0;
  while ((pos = doc.find("```sql\n", pos)) != std::string::npos) {
    const std::size_t end = doc.find("```\n", pos + 7);
    ASSERT_NE(end, std::string::npos);
    const std::string block = doc.substr(pos + 7, end - pos - 7);
    std::size_t s = 0, e;
    while ((e = block.find(";\n", s)) != std::string::npos) {
      const std::string sql = block.substr(s, e - s + 1);
      s = e + 2;
      std::string escaped;
      for (char c : sql)
        escaped += (c == '"' || c == '\\' || c == '$' || c == '`') ? std::string("\\") + c : std::string(1, c);
      const auto r = Homeo("query " + Run().string() + " \"" + escaped + "\" --format csv");
      EXPECT_EQ(r.code, 0) << sql << "\n" << r.output;
      ++statements;
      if (pos > thesis) {
        ++thesis_statements;
        EXPECT_GE(std::count(r.output.begin(), r.output.end(), '\n'), 2) << "no rows:\n" << sql;
      }
    }
    pos = end;
  }
  EXPECT_GE(statements, 10);
  EXPECT_GE(thesis_statements, 7);
}

// --- pareto ------------------------------------------------------------------------------------

TEST_F(Golden, ParetoRanksMatchDominanceComputedFromSqlAndAreStored) {
  const auto r = Homeo("pareto " + Run().string() + " --max coverage --min pred_error --format csv --name t1");
  ASSERT_EQ(r.code, 0) << r.output;
  // Rank 1 = no other point has coverage ≥ and error ≤ with one strict.
  const auto means = RoverMeans(Run() / "results.sqlite");
  ASSERT_EQ(means.size(), 8u);  // the homeokinetic rover's points; the noise rover has no pred_error
  std::set<std::string> front;
  for (const auto& [k, a] : means) {
    bool dominated = false;
    for (const auto& [k2, b] : means)
      dominated =
          dominated || (b.first >= a.first && b.second <= a.second && (b.first > a.first || b.second < a.second));
    if (!dominated) front.insert(k);
  }
  const auto stored =
      Sql(Run() / "results.sqlite",
          "SELECT json_extract(point, '$.\"controller.eps_c\"') || ',' || json_extract(point, '$.\"model.eps_a\"') "
          "|| ',' || json_extract(point, '$.\"robot.terrain.difficulty\"'), rank, mean, n, trials "
          "FROM pareto WHERE analysis = 't1' AND objective = 'coverage'");
  std::set<std::string> stored_front;
  for (const auto& row : stored) {
    if (row[1] == "1") stored_front.insert(row[0]);
    EXPECT_EQ(row[4], "2") << row[0];
  }
  EXPECT_FALSE(front.empty());
  EXPECT_EQ(stored.size(), means.size());
  // The SQL key prints reals as SQLite does (0.1 → "0.1", 0.0 → "0.0"); both sides use SQLite text.
  EXPECT_EQ(stored_front, front);
  // Re-running an analysis replaces its rows instead of adding to them.
  ASSERT_EQ(Homeo("pareto " + Run().string() + " --max coverage --min pred_error --name t1 -f json").code, 0);
  EXPECT_EQ(Sql(Run() / "results.sqlite", "SELECT count(*) FROM pareto WHERE analysis = 't1'")[0][0],
            std::to_string(2 * means.size()));
}

// Trials without a value of every objective stay out: the pendulum's state_coverage points hold
// only pendulum trials, not the toy system's or the rover's at the same learning rates.
TEST_F(Golden, ParetoUsesOnlyTrialsWithEveryObjective) {
  const auto r = Homeo("pareto " + Run().string() + " --max state_coverage --min pred_error --format csv --no-store");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto sql =
      Sql(Run() / "results.sqlite",
          "SELECT \"controller.eps_c\", \"model.eps_a\", avg(pred_error), count(*) FROM results WHERE status = 'done' "
          "AND \"robot.kind\" = 'pendulum' GROUP BY 1, 2");
  ASSERT_EQ(sql.size(), 4u);
  std::istringstream in(r.output);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header,
            "controller.eps_c,model.eps_a,rank,trials,state_coverage_mean,state_coverage_sd,state_coverage_ci95,"
            "state_coverage_n,pred_error_mean,pred_error_sd,pred_error_ci95,pred_error_n,hypervolume");
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.rfind("reference:", 0) == 0) continue;  // stderr, merged by Homeo()
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
    ASSERT_EQ(c.size(), 13u) << line;
    EXPECT_EQ(c[3], "2");
    EXPECT_EQ(c[11], "2");
    bool found = false;
    for (const auto& q : sql)
      if (std::stod(q[0]) == std::stod(c[0]) && std::stod(q[1]) == std::stod(c[1])) {
        found = true;
        EXPECT_NEAR(std::stod(c[8]), std::stod(q[2]), 1e-15 * std::abs(std::stod(q[2])));
      }
    EXPECT_TRUE(found) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 4);
  const auto t = Homeo("pareto " + Run().string() + " --max state_coverage --min pred_error --no-store");
  EXPECT_NE(t.output.find("pareto: max state_coverage, min pred_error; 8 done trials at 4 points in 1 group\n"
                          "over: controller.eps_c, model.eps_a\n"
                          "left out: 28 done trials without a value of every objective\n"),
            std::string::npos)
      << t.output;
}

TEST_F(Golden, ParetoGroupsCarryHypervolumeAgainstTheGivenReference) {
  const auto r =
      Homeo("pareto " + Run().string() +
            " --max coverage --min pred_error --by robot.terrain.difficulty --ref 0,1 --format json --no-store");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("\"reference\": [0, 1], \"reference_derived\": false"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("{\"by\": {\"robot.terrain.difficulty\": 0.0}"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("{\"by\": {\"robot.terrain.difficulty\": 1.0}"), std::string::npos) << r.output;
  // With the reference at (0, 1) a single front point (c, e) dominates c · (1 − e); check the
  // hypervolume of each group against the staircase of its front computed here.
  for (const char* alpha : {"0.0", "1.0"}) {
    auto pts =
        Sql(Run() / "results.sqlite",
            std::string(
                "SELECT avg(coverage), avg(pred_error) FROM results WHERE status = 'done' AND pred_error IS NOT NULL "
                "AND coverage IS NOT NULL AND \"robot.terrain.difficulty\" = ") +
                alpha + " GROUP BY \"controller.eps_c\", \"model.eps_a\"");
    std::vector<std::pair<double, double>> v;  // (error, coverage)
    for (const auto& p : pts) v.push_back({std::stod(p[1]), std::stod(p[0])});
    std::sort(v.begin(), v.end());
    double hv = 0, best = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      // Slab between this error and the next: covered up to the best coverage so far.
      best = std::max(best, v[i].second);
      const double next = i + 1 < v.size() ? v[i + 1].first : 1.0;
      hv += best * (next - v[i].first);
    }
    const auto at = r.output.find(std::string("{\"by\": {\"robot.terrain.difficulty\": ") + alpha + "}");
    const auto hv_at = r.output.find("\"hypervolume\": ", at);
    ASSERT_NE(hv_at, std::string::npos);
    EXPECT_NEAR(std::stod(r.output.substr(hv_at + 15)), hv, 1e-12) << alpha;
  }
  // --no-store: nothing written.
  EXPECT_EQ(Sql(Run() / "results.sqlite", "SELECT count(*) FROM pareto WHERE analysis LIKE '%difficulty%'")[0][0], "0");
}

TEST_F(Golden, ParetoBadInputExitsTwoWithItsReason) {
  const std::string d = Run().string();
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--max coverag --min pred_error",
       "error: pareto: \"coverag\" is not a metric of this run (did you mean \"coverage\"?); metrics and other numeric "
       "columns: wall_time, steps, c_diag, coverage, full_turns, full_turns_neg, full_turns_pos, mean_abs_x, "
       "mean_abs_y, mean_speed, path_length, pred_error, sign_changes, state_coverage, stuck, tle, upright\n"},
      {"--max coverage --min pred_error --by model.knd",
       "error: pareto: \"model.knd\" is not a parameter of this run (did you mean \"model.kind\"?); parameters: "},
      {"--max coverage --min pred_error --ref 1", "error: pareto: --ref has 1 values for 2 objectives\n"},
      {"--max coverage --min pred_error --ref 1,x", "error: --ref: \"x\" is not a number\n(see 'homeo --help')\n"},
      {"--max coverage --min coverage", "error: pareto: objective \"coverage\" is given twice\n"},
      {"--max coverage --min pred_error --format xml", "error: --format must be table, csv or json, not \"xml\"\n"},
      {"--min pred_error --where \"\\\"robot.kind\\\" = 'hexapod'\"",
       "error: pareto: no done trial has a value of every objective (no done trials match --where)\n"},
      {"", "error: pareto needs at least one objective: --max NAME or --min NAME\n(see 'homeo --help')\n"},
      {"--ma coverage --min pred_error", "error: unrecognised option '--ma'\n"},
      {"--max coverage --min pred_error --where \"1) OR (1\"",
       "error: pareto: condition \"1) OR (1\": unbalanced parentheses\n"},
      {"--max coverage --min pred_error --where \"1 -- x\"",
       "error: pareto: condition \"1 -- x\": no comments in a condition\n"},
  };
  for (const auto& c : cases) {
    const auto r = Homeo("pareto " + d + " " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.substr(0, c.message.size()), c.message) << c.args;
  }
  // A damaged database is a storage error (exit 1), not bad input.
  const fs::path broken = *root_ / "broken";
  fs::create_directories(broken);
  std::ofstream(broken / "results.sqlite") << std::string(4096, 'x');
  for (const std::string& cmd : {"pareto " + broken.string() + " --max coverage",
                                 "query " + broken.string() + " \"SELECT count(*) FROM trials\""}) {
    const auto b = Homeo(cmd);
    EXPECT_EQ(b.code, 1) << cmd;
    EXPECT_EQ(b.output.substr(0, 16), "error: storage: ") << b.output;
  }
  const auto nodir = Homeo("pareto /nonexistent --max coverage");
  EXPECT_EQ(nodir.code, 2);
  EXPECT_EQ(nodir.output, "error: /nonexistent is not a directory\n");
}

// --- report ------------------------------------------------------------------------------------

namespace {

/// The report's structure: headings, images, data links and table headers of report.md.
std::string Structure(const std::string& md) {
  std::istringstream in(md);
  std::string line, out;
  bool in_table = false;
  while (std::getline(in, line)) {
    const bool table = line.rfind("|", 0) == 0;
    if (line.rfind("#", 0) == 0 || line.rfind("![", 0) == 0 || (table && !in_table))
      out += line + "\n";
    else if (line.rfind("- ", 0) == 0)
      out += line.substr(0, line.find(':')) + "\n";  // provenance keys
    in_table = table;
  }
  // Trial keys in panel titles are content hashes; keep them (they are part of the golden run).
  return out;
}

}  // namespace

TEST_F(Golden, ReportDocumentHasTheGoldenOutlineAndBothRenderingsFollowIt) {
  // In-process: the document model itself has the golden structure, and report.md, rendered
  // from it, has the same outline.
  homeo::engine::ReportOptions o;
  o.dir = Run().string();
  o.out = (*root_ / "report-doc").string();
  homeo::engine::ReportObserver quiet;
  const auto s = homeo::engine::WriteReport(o, quiet);
  EXPECT_EQ(s.bad, 0);
  ASSERT_EQ(s.claims.size(), 1u);  // the spec's claim, evaluated as homeo check does
  EXPECT_EQ(s.claims[0].status, homeo::engine::ClaimStatus::kPass) << s.claims[0].why;
  EXPECT_EQ(s.document.claims_passed, 1u);
  EXPECT_EQ(homeo::engine::RenderOutline(s.document), ReadFile(kGolden / "report-small.structure"));
  EXPECT_EQ(Structure(ReadFile(s.markdown)), homeo::engine::RenderOutline(s.document));
  EXPECT_EQ(homeo::engine::RenderMarkdown(s.document), ReadFile(s.markdown));
  EXPECT_EQ(homeo::engine::RenderHtml(s.document), ReadFile(s.index));
}

TEST_F(Golden, ReportHasTheGoldenStructureEscapesSpecTextAndNamesItsProvenance) {
  const fs::path out = *root_ / "report";
  const auto r = Homeo("report " + Run().string() + " --out " + out.string() + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string md = ReadFile(out / "report.md"), html = ReadFile(out / "index.html");
  const std::string structure = Structure(md);
  const fs::path golden = kGolden / "report-small.structure";
  if (std::getenv("HOMEO_UPDATE_GOLDEN")) std::ofstream(golden) << structure;
  EXPECT_EQ(structure, ReadFile(golden)) << "HOMEO_UPDATE_GOLDEN=1 rewrites " << golden;
  // Every image is a drawn SVG and every data file exists.
  const std::regex img("<img src=\"([^\"]+)\"");
  int images = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), img); it != std::sregex_iterator(); ++it, ++images) {
    const fs::path svg = out / (*it)[1].str();
    ASSERT_TRUE(fs::exists(svg)) << svg;
    const std::string text = ReadFile(svg);
    EXPECT_NE(text.find("<svg"), std::string::npos) << svg;
    EXPECT_NE(text.find("</svg>"), std::string::npos) << svg;
  }
  EXPECT_GE(images, 14);
  const std::regex dat("href=\"(plots/[^\"]+\\.dat)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), dat); it != std::sregex_iterator(); ++it)
    EXPECT_TRUE(fs::exists(out / (*it)[1].str())) << (*it)[1].str();
  EXPECT_EQ(html.find("Not drawn"), std::string::npos);
  // Spec text is text: the description, the declared plot's title and the spec listing.
  EXPECT_EQ(html.find("<b>tags</b>"), std::string::npos);
  EXPECT_EQ(html.find("<i>coverage</i>"), std::string::npos);
  EXPECT_NE(
      html.find("Golden study of the report test: &lt;b&gt;tags&lt;/b&gt; &amp; &quot;quotes&quot; are text, not HTML"),
      std::string::npos);
  EXPECT_NE(html.find("&lt;i&gt;coverage&lt;/i&gt; &amp; path length: &#39;every&#39; &quot;rover&quot; point"),
            std::string::npos);
  // The declared plot's title reached gnuplot intact (single quotes doubled in the script).
  EXPECT_NE(ReadFile(out / "plots/01-scatter-coverage.svg")
                .find("<text>&lt;i>coverage&lt;/i> &amp; path length: 'every' \"rover\" point</text>"),
            std::string::npos);
  // Provenance: the spec hash of the run, and the versions.
  const std::string hash = Sql(Run() / "results.sqlite", "SELECT spec_hash FROM studies")[0][0];
  EXPECT_NE(html.find("<li>spec hash: " + hash + "</li>"), std::string::npos);
  for (const char* key : {"<li>homeo: 0.", "<li>ODE: ", "<li>HDF5: 1.", "<li>SQLite: 3.", "<li>gnuplot: gnuplot ",
                          "<li>host: ", "<li>date: 20"})
    EXPECT_NE(html.find(key), std::string::npos) << key;
  // The points table has every parameter point (18) and the CSV the same.
  const std::string csv = ReadFile(out / "points.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 19);
}

TEST_F(Golden, ReportOfADeclaredPlotThatCannotBeDrawnSaysWhyAndExitsTwo) {
  // A copy of the run whose spec declares a series the toy system does not have.
  const fs::path copy = *root_ / "bad-plot";
  fs::remove_all(copy);
  fs::copy(Run(), copy, fs::copy_options::recursive);
  std::string spec = ReadFile(copy / "study.toml");
  spec += "\n[[report.plot]]\nkind = \"path\"\nx = \"t\"\ny = \"x[3]\"\nwhere = \"\\\"robot.kind\\\" = 'toy1d'\"\n";
  std::ofstream(copy / "study.toml") << spec;
  const auto r = Homeo("report " + copy.string() + " -q");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("error: report: plot 2 (x[3] against t): \"x[3]\": dataset x has 1 columns\n"),
            std::string::npos)
      << r.output;
  const std::string html = ReadFile(copy / "report/index.html");
  EXPECT_NE(html.find("<p class=\"error\">Not drawn: &quot;x[3]&quot;: dataset x has 1 columns</p>"),
            std::string::npos);
  // The other plots are still drawn.
  EXPECT_TRUE(fs::exists(copy / "report/plots/03-line-pred-error.svg"));
}

TEST_F(Golden, ReportOfARunWithNothingDoneYetIsWrittenWithNotes) {
  const fs::path copy = *root_ / "not-done";
  fs::remove_all(copy);
  fs::copy(Run(), copy, fs::copy_options::recursive);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((copy / "results.sqlite").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE trials SET status = 'pending'", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  const auto r = Homeo("report " + copy.string() + " -q");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(
                "note: report: plot 1 (<i>coverage</i> & path length: 'every' \"rover\" point): no done trials match "
                "\"robot.kind\" = 'rover'\n"),
            std::string::npos)
      << r.output;
  const std::string html = ReadFile(copy / "report/index.html");
  EXPECT_NE(html.find("<tr><td>36</td><td>0</td><td>0</td><td>36</td></tr>"), std::string::npos);
  EXPECT_EQ(html.find("<img "), std::string::npos);
}

TEST_F(Golden, ReportWithoutGnuplotKeepsItsDataAndSaysWhatIsMissing) {
  const fs::path out = *root_ / "nognuplot";
  const auto r = Homeo("report " + Run().string() + " --out " + out.string() + " -q --gnuplot /nonexistent/gnuplot");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("error: report: gnuplot not found (\"/nonexistent/gnuplot\"; Debian package gnuplot-nox, "
                          "installed by scripts/setup)\n"),
            std::string::npos)
      << r.output;
  EXPECT_TRUE(fs::exists(out / "plots/02-line-pred-error.dat"));
  EXPECT_TRUE(fs::exists(out / "plots/02-line-pred-error.gp"));
  EXPECT_TRUE(fs::exists(out / "index.html"));
}

// Renders the report in headless Chromium: every image loads, the console stays empty, and the
// screenshot is kept under the build directory (test-artifacts/report.png).
TEST_F(Golden, ReportRendersInHeadlessChromium) {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) {
    if (std::getenv("HOMEO_REQUIRE_CHROMIUM")) FAIL() << "chromium is not installed (scripts/setup installs it)";
    GTEST_SKIP() << "chromium is not installed";
  }
  const fs::path out = *root_ / "browser";
  ASSERT_EQ(Homeo("report " + Run().string() + " --out " + out.string() + " -q").code, 0);
  const std::string html = ReadFile(out / "index.html");
  long images = 0;
  for (std::size_t p = 0; (p = html.find("<img ", p)) != std::string::npos; ++p) ++images;
  ASSERT_GE(images, 14);
  const fs::path profile = *root_ / "chromium-profile";
  fs::create_directories(profile);
  const std::string common = std::string(chromium) +
                             " --headless --no-sandbox --disable-gpu --user-data-dir=" + profile.string() +
                             " --enable-logging=stderr --v=0 --virtual-time-budget=10000 ";
  const std::string url = "file://" + fs::absolute(out / "index.html").string();
  const fs::path dom = *root_ / "dom.html", log = *root_ / "chromium.log";
  ASSERT_EQ(std::system((common + "--dump-dom " + url + " > " + dom.string() + " 2> " + log.string()).c_str()), 0)
      << ReadFile(log);
  const std::string d = ReadFile(dom);
  EXPECT_NE(d.find("data-images-loaded=\"" + std::to_string(images) + "\""), std::string::npos) << d.substr(0, 2000);
  EXPECT_NE(d.find("data-images-broken=\"0\""), std::string::npos);
  const std::string l = ReadFile(log);
  EXPECT_EQ(l.find("CONSOLE"), std::string::npos) << l;
  const fs::path artifacts = fs::path(HOMEO_BUILD_DIR) / "test-artifacts";
  fs::create_directories(artifacts);
  const fs::path png = artifacts / "report.png";
  fs::remove(png);
  ASSERT_EQ(std::system((common + "--window-size=1200,2400 --screenshot=" + png.string() + " " + url + " > " +
                         log.string() + " 2>&1")
                            .c_str()),
            0)
      << ReadFile(log);
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 20000u);
  const std::string head = ReadFile(png).substr(0, 8);
  EXPECT_EQ(head, std::string("\x89PNG\r\n\x1a\n", 8));
}
