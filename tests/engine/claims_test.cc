// Claims ([[claim]], docs/claims.md): spec validation, trial keys untouched by claims, evaluation
// of every relation on a golden table written into a real run's database, and `homeo check`'s
// output and exit codes.

#include <gtest/gtest.h>

#include <cmath>

#include "homeo/report/claims.h"
#include "homeo/spec/spec.h"
#include "util.h"

using namespace homeo_test;
using homeo::engine::ClaimResult;
using homeo::engine::ClaimStatus;

namespace {

const char* kStudy = R"([study]
name = "claims"
repetitions = 2
duration = 1.0
[robot]
kind = "toy1d"
[sweep.grid]
"robot.noise" = [0.01, 0.2]
)";

/// A claim that holds for any toy1d run: the prediction error is a non-negative mean square.
const char* kPassingClaim = R"(
[[claim]]
name = "error-non-negative"
source = "Eq 2.3"
statement = "the prediction error is a mean square"
query = "SELECT \"robot.noise\", pred_error FROM results"
relation = "range"
min = 0
)";

std::string SpecError(const std::string& text) {
  try {
    homeo::engine::ParseSpecText(text, "s.toml");
  } catch (const homeo::engine::SpecError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string Claim(const std::string& body) {
  return std::string(kStudy) + "[[claim]]\nname = \"c\"\nsource = \"Fig 1\"\nstatement = \"s\"\n" + body;
}

/// Writes `sql` into a database with the SQLite C API (the golden rows of the evaluation tests).
void Exec(const fs::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_close(db);
}

class Claims : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(TempDir("claims"));
    Write(*root_ / "study.toml", std::string(kStudy) + kPassingClaim);
    const auto r = Homeo("run " + (*root_ / "study.toml").string() + " -q --out " + Run().string());
    ASSERT_EQ(r.code, 0) << r.output;
    // The golden rows: series of (group, value) with known statistics, NULLs for failed trials.
    Exec(Run() / "results.sqlite",
         "CREATE TABLE golden(series TEXT, grp, v);"
         "INSERT INTO golden VALUES"
         " ('up', 1, 1.0), ('up', 1, 1.2), ('up', 2, 2.0), ('up', 2, 2.1), ('up', 2, NULL),"
         " ('up', 3, 3.0), ('up', 3, 3.3), ('up', 4, 4.1), ('up', 4, 3.9),"
         " ('flat', 1, 5), ('flat', 2, 5), ('flat', 3, 5), ('flat', 4, 5),"
         " ('few', 1, 1), ('few', 2, 2), ('few', 3, 3),"
         " ('single', 1, 1), ('single', 1, 2), ('single', 2, 3),"
         " ('nulls', 1, NULL), ('nulls', 2, NULL),"
         " ('hi', 1, 10), ('hi', 1, 11), ('hi', 1, 12), ('hi', 2, 10), ('hi', 2, 12),"
         " ('lo', 1, 1), ('lo', 1, 2), ('lo', 1, 3),"
         " ('text', 'a', 1), ('text', 'b', 2), ('text', 'c', 3), ('text', 'd', 4);");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path Run() { return *root_ / "run"; }
  static fs::path* root_;

  /// Evaluates one claim written as TOML keys (its query on the golden table).
  static ClaimResult Eval(const std::string& body) {
    const auto spec = homeo::engine::ParseSpecText(Claim(body), "s.toml");
    const auto results = homeo::engine::EvaluateClaims(Run(), spec.claims);
    EXPECT_EQ(results.size(), 1u);
    return results.at(0);
  }
};
fs::path* Claims::root_ = nullptr;

std::string Series(const std::string& s, bool group = true) {
  return std::string("\"SELECT ") + (group ? "grp, " : "") + "v FROM golden WHERE series = '" + s + "'\"";
}

}  // namespace

// --- the spec ----------------------------------------------------------------------------------

TEST(ClaimSpec, ParsedWithEveryKey) {
  const auto spec = homeo::engine::ParseSpecText(
      Claim("query = \"SELECT 1\"\nrelation = \"range\"\nmin = 1\nmax = 2.5\n") +
          "[[claim]]\nname = \"d\"\nsource = \"Fig 2\"\nstatement = \"t\"\nquery = \"SELECT 1\"\n"
          "query_b = \"SELECT 2\"\nrelation = \"less\"\n",
      "s.toml");
  ASSERT_EQ(spec.claims.size(), 2u);
  const auto& c = spec.claims[0];
  EXPECT_EQ(c.name, "c");
  EXPECT_EQ(c.source, "Fig 1");
  EXPECT_EQ(c.statement, "s");
  EXPECT_EQ(c.relation, "range");
  EXPECT_EQ(c.min, 1.0);
  EXPECT_EQ(c.max, 2.5);
  EXPECT_EQ(c.loc.Str(), "s.toml:9:1");
  EXPECT_EQ(spec.claims[1].query_b, "SELECT 2");
  EXPECT_FALSE(spec.claims[1].min.has_value());
}

TEST(ClaimSpec, ErrorsNameLocationKeyExpectedAndFound) {
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"decreasng\"\n")),
            "s.toml:14:12: claim[0].relation: expected one of range, increasing, decreasing, greater, less, found "
            "string \"decreasng\" (did you mean \"decreasing\"?)");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"range\"\n")),
            "s.toml:9:1: claim[0].min: required key is missing for a range (min, max or both)");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"greater\"\n")),
            "s.toml:9:1: claim[0].query_b: required key is missing for greater (the query of side B)");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"increasing\"\nquery_b = \"SELECT 2\"\n")),
            "s.toml:15:11: claim[0].query_b: only greater and less claims have query_b");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"less\"\nquery_b = \"SELECT 2\"\nmax = 1\n")),
            "s.toml:16:7: claim[0].max: only range claims have min and max");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"range\"\nmin = 2\nmax = 1\n")),
            "s.toml:16:7: claim[0].max: expected a value >= min = 2.0, found 1.0");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"range\"\nmin = \"low\"\n")),
            "s.toml:15:7: claim[0].min: expected a number, found string \"low\"");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\nrelation = \"range\"\nmin = 0\nsql = \"x\"\n")),
            "s.toml:16:1: claim[0].sql: unknown key");
  EXPECT_EQ(SpecError(Claim("qurey = \"SELECT 1\"\n")),
            "s.toml:13:1: claim[0].qurey: unknown key (did you mean \"query\"?)");
  EXPECT_EQ(SpecError(Claim("relation = \"range\"\nmin = 0\n")), "s.toml:9:1: claim[0].query: required key is missing");
  EXPECT_EQ(SpecError(Claim("query = \"  \"\nrelation = \"range\"\nmin = 0\n")),
            "s.toml:13:9: claim[0].query: expected a non-empty string, found \"\"");
  EXPECT_EQ(SpecError(Claim("query = \"SELECT 1\"\n")),
            "s.toml:9:1: claim[0].relation: required key is missing (one of range, increasing, decreasing, greater, "
            "less)");
  EXPECT_EQ(SpecError(std::string(kStudy) + "[[claim]]\nname = \"Big One\"\n"),
            "s.toml:10:8: claim[0].name: expected a name of lowercase letters, digits, '_' and '-', found string "
            "\"Big One\"");
  const std::string twice = std::string(kStudy) + kPassingClaim + kPassingClaim;
  EXPECT_EQ(SpecError(twice),
            "s.toml:19:8: claim[1].name: expected a name unique in the study, found string \"error-non-negative\" "
            "again (first at line 11, column 8)");
  EXPECT_EQ(SpecError("claim = 3\n" + std::string(kStudy)),
            "s.toml:1:1: claim: expected an array of tables ([[claim]]), found integer 3");
}

TEST(ClaimSpec, ClaimsChangeNoTrialKeyNorThePlan) {
  const auto plain = homeo::engine::Expand(homeo::engine::ParseSpecText(kStudy, "s.toml"));
  const auto spec = homeo::engine::ParseSpecText(std::string(kStudy) + kPassingClaim, "s.toml");
  ASSERT_EQ(spec.claims.size(), 1u);
  const auto claimed = homeo::engine::Expand(spec);
  ASSERT_EQ(plain.size(), 4u);
  ASSERT_EQ(claimed.size(), plain.size());
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(claimed[i].key, plain[i].key);
    EXPECT_EQ(claimed[i].seed, plain[i].seed);
    EXPECT_EQ(claimed[i].params, plain[i].params);
  }
}

// --- evaluation on the golden table --------------------------------------------------------------

TEST_F(Claims, RangePassFailAndMissing) {
  auto r = Eval("query = " + Series("up") + "\nrelation = \"range\"\nmin = 1\nmax = 4.5\n");
  EXPECT_EQ(r.status, ClaimStatus::kPass) << r.why;
  ASSERT_EQ(r.measures.size(), 4u);
  EXPECT_EQ(r.nulls, 1u);  // the NULL of group 2 is skipped and counted
  EXPECT_EQ(r.measures[1].group, "2");
  EXPECT_EQ(r.measures[1].n, 2u);
  EXPECT_NEAR(r.measures[1].estimate, 2.05, 1e-12);
  // Two values 2.0, 2.1: sd = 0.1/√2, half-width t(0.975, 1) · sd / √2 = 12.7062 · 0.05.
  EXPECT_NEAR(r.measures[1].high - 2.05, 12.706204736174698 * 0.05, 1e-9);

  r = Eval("query = " + Series("up") + "\nrelation = \"range\"\nmax = 3\n");
  EXPECT_EQ(r.status, ClaimStatus::kFail);
  EXPECT_EQ(r.why, "group 3: mean 3.15 is above max 3");

  r = Eval("query = " + Series("single") + "\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.status, ClaimStatus::kMissing);
  EXPECT_EQ(r.why, "group 2 has 1 value; a confidence interval needs 2");

  r = Eval("query = " + Series("nulls", false) + "\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.status, ClaimStatus::kMissing);
  EXPECT_EQ(r.why, "the query returned no values (2 NULL skipped)");
  EXPECT_EQ(r.nulls, 2u);
}

TEST_F(Claims, TrendsBySpearmanWithFisherInterval) {
  // x ranks 1.5 1.5 3.5 3.5 5.5 5.5 7.5 7.5, y ranks 1 2 3 4 5 6 8 7: ρ = 40 / √(40 · 42).
  auto r = Eval("query = " + Series("up") + "\nrelation = \"increasing\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kPass) << r.why;
  ASSERT_EQ(r.measures.size(), 1u);
  const double rho = 40 / std::sqrt(40.0 * 42.0);
  EXPECT_NEAR(r.measures[0].estimate, rho, 1e-12);
  EXPECT_EQ(r.measures[0].n, 8u);
  EXPECT_NEAR(r.measures[0].low, std::tanh(std::atanh(rho) - 1.959963984540054 * 1.06 / std::sqrt(5.0)), 1e-9);
  EXPECT_EQ(homeo::engine::MeasuredText(r), "rho = 0.9759 [0.8549, 0.9962] (n 8) (1 NULL skipped)");

  r = Eval("query = " + Series("up") + "\nrelation = \"decreasing\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kFail);
  EXPECT_EQ(r.why, "rho's 95 % interval [0.8549, 0.9962] does not lie below 0");

  r = Eval("query = " + Series("flat") + "\nrelation = \"increasing\"\n");  // constant: ρ taken as 0
  EXPECT_EQ(r.status, ClaimStatus::kFail);
  EXPECT_EQ(r.measures.at(0).estimate, 0.0);

  r = Eval("query = " + Series("few") + "\nrelation = \"decreasing\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kMissing);
  EXPECT_EQ(r.why, "needs 4 rows for an interval of rho, found 3");

  r = Eval("query = " + Series("text") + "\nrelation = \"increasing\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);
  EXPECT_EQ(r.why, "query: expected numbers in the group column, found \"a\"");

  r = Eval("query = " + Series("up", false) + "\nrelation = \"increasing\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);
  EXPECT_EQ(r.why, "query: increasing needs rows (group, value), found one column");
}

TEST_F(Claims, ComparisonsByWelch) {
  // A = 10, 11, 12; B = 1, 2, 3: difference 9, se √(2/3), df 4.
  const std::string ab =
      "query = \"SELECT v FROM golden WHERE series = 'hi' AND grp = 1\"\n"
      "query_b = \"SELECT v FROM golden WHERE series = 'lo'\"\n";
  auto r = Eval(ab + "relation = \"greater\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kPass) << r.why;
  ASSERT_EQ(r.measures.size(), 1u);
  EXPECT_DOUBLE_EQ(r.measures[0].estimate, 9.0);
  EXPECT_NEAR(r.measures[0].low, 9 - 2.7764451051977987 * std::sqrt(2.0 / 3), 1e-9);
  EXPECT_EQ(r.measures[0].n, 3u);
  EXPECT_EQ(r.measures[0].n_b, 3u);

  r = Eval(ab + "relation = \"less\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kFail);
  EXPECT_EQ(r.why, "the 95 % interval of A - B [6.733, 11.27] does not lie below 0");

  // By group: group 2 has no values in B → missing data.
  r = Eval("query = " + Series("hi") + "\nquery_b = " + Series("lo") + "\nrelation = \"greater\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kMissing);
  EXPECT_EQ(r.why, "group 2 has 2 values in query and 0 in query_b; an interval needs 2 on each side");
  ASSERT_EQ(r.measures.size(), 2u);
  EXPECT_TRUE(r.measures[0].enough);

  r = Eval("query = " + Series("hi") + "\nquery_b = " + Series("lo", false) + "\nrelation = \"greater\"\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);
}

TEST_F(Claims, TheUsersFailingSqlIsAnErrorOfItsClaimAndWritesNothing) {
  auto r = Eval("query = \"SELECT nope FROM golden\"\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);
  EXPECT_EQ(r.why.rfind("query: ", 0), 0u) << r.why;
  EXPECT_NE(r.why.find("nope"), std::string::npos) << r.why;

  r = Eval("query = \"DELETE FROM golden\"\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);
  EXPECT_NE(r.why.find("read-only"), std::string::npos) << r.why;
  EXPECT_EQ(Count(Run() / "results.sqlite", "SELECT count(*) FROM golden"), 33);

  r = Eval("query = \"SELECT v FROM golden; SELECT 1\"\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.status, ClaimStatus::kError);

  r = Eval("query = \"SELECT series, grp, v FROM golden\"\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.why, "query: expected 1 or 2 columns (group, value), found 3");

  r = Eval("query = \"SELECT grp, series FROM golden WHERE series = 'up'\"\nrelation = \"range\"\nmin = 0\n");
  EXPECT_EQ(r.why, "query: row 1: expected a finite number in column \"series\", found \"up\"");
}

// --- homeo check ---------------------------------------------------------------------------------

TEST_F(Claims, CheckExitsZeroThreeOrTwo) {
  // The run's stored spec: one claim that holds.
  auto r = Homeo("check " + Run().string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("error-non-negative  Eq 2.3  the prediction error is a mean square  mean >= 0"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("1 of 1 claims passed"), std::string::npos) << r.output;

  // Another spec's claims against the same run: one failing, one missing data → 3.
  const fs::path other = *root_ / "other.toml";
  Write(other, std::string(kStudy) +
                   "[[claim]]\nname = \"too-big\"\nsource = \"Fig 3.2\"\nstatement = \"large errors\"\n"
                   "query = \"SELECT pred_error FROM results\"\nrelation = \"range\"\nmin = 10\n"
                   "[[claim]]\nname = \"no-data\"\nsource = \"Fig 3.2\"\nstatement = \"nothing\"\n"
                   "query = \"SELECT pred_error FROM results WHERE 0\"\nrelation = \"range\"\nmax = 10\n");
  r = Homeo("check " + Run().string() + " --spec " + other.string() + " --format csv");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_EQ(r.output.find("error-non-negative"), std::string::npos) << "only the claims of --spec: " << r.output;
  EXPECT_NE(r.output.find("claim,source,statement,relation,measured (95 % CI),result,why\n"), std::string::npos);
  EXPECT_NE(r.output.find(",FAIL,"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no-data,Fig 3.2,nothing,mean <= 10,,MISSING,the query returned no values\n"),
            std::string::npos)
      << r.output;

  r = Homeo("check " + Run().string() + " --spec " + other.string() + " --format json");
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.output.find("\"name\": \"too-big\""), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"result\": \"MISSING\""), std::string::npos) << r.output;

  // The user's SQL failing: bad input, 2, with the claim named.
  const fs::path bad = *root_ / "bad.toml";
  Write(bad, Claim("query = \"SELECT nope FROM results\"\nrelation = \"range\"\nmin = 0\n"));
  r = Homeo("check " + Run().string() + " --spec " + bad.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("error: check: claim c: query: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ERROR"), std::string::npos) << r.output;

  // A bad spec, a directory that is not a run, a bad format: 2.
  Write(bad, Claim("query = \"SELECT 1\"\nrelation = \"rising\"\n"));
  r = Homeo("check " + Run().string() + " --spec " + bad.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output, "error: " + bad.string() +
                          ":14:12: claim[0].relation: expected one of range, increasing, decreasing, greater, less, "
                          "found string \"rising\"\n");
  r = Homeo("check " + (*root_ / "nothing").string());
  EXPECT_EQ(r.code, 2) << r.output;
  r = Homeo("check " + Run().string() + " --format xml");
  EXPECT_EQ(r.code, 2) << r.output;

  // A spec without claims: says so, exits 0.
  Write(bad, kStudy);
  r = Homeo("check " + Run().string() + " --spec " + bad.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "no claims in " + bad.string() + " (declare them with [[claim]], docs/claims.md)\n");

  r = Homeo("check --help");
  EXPECT_EQ(r.code, 0);
  for (const char* word : {"range", "increasing", "decreasing", "greater", "less", "exit codes", "MISSING"})
    EXPECT_NE(r.output.find(word), std::string::npos) << word;
}
