#include "homeo/report/claims.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <stdexcept>

#include "homeo/analysis/stats.h"
#include "homeo/data/storage_error.h"
#include "homeo/report/table_format.h"

namespace homeo::engine {
namespace {

/// The claim's input cannot be evaluated: its SQL failed or returned the wrong shape (kError).
class ClaimInputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The values of one query, by group.
struct Sample {
  bool has_group = false;           ///< two columns (group, value)
  bool numeric_groups = true;       ///< every group is a number (then groups are ordered by it)
  std::vector<std::string> groups;  ///< display order
  std::map<std::string, std::vector<double>> values;
  std::map<std::string, double> group_number;
  std::vector<double> xs, ys;  ///< per row (group as a number, value), for rank correlations
  std::size_t nulls = 0;
};

std::optional<double> ParseNumber(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

Sample ReadSample(data::ResultsDb& db, const std::string& sql, const std::string& key) {
  data::ResultsDb::Table t;
  try {
    t = db.Query(sql);
  } catch (const data::QueryError& e) {
    throw ClaimInputError(key + ": " + e.what());
  }
  if (t.columns.empty() || t.columns.size() > 2)
    throw ClaimInputError(key + ": expected 1 or 2 columns (group, value), found " + std::to_string(t.columns.size()));
  Sample s;
  s.has_group = t.columns.size() == 2;
  const std::size_t vc = t.columns.size() - 1;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    if (!row[vc] || (s.has_group && !row[0])) {
      ++s.nulls;  // a failed trial (NaN metrics are stored as NULL), or a NULL group
      continue;
    }
    const auto v = ParseNumber(*row[vc]);
    if (!v)
      throw ClaimInputError(key + ": row " + std::to_string(r + 1) + ": expected a finite number in column \"" +
                            t.columns[vc] + "\", found \"" + *row[vc] + "\"");
    const std::string g = s.has_group ? *row[0] : "";
    auto [it, fresh] = s.values.try_emplace(g);
    if (fresh) {
      s.groups.push_back(g);
      if (const auto gn = ParseNumber(g))
        s.group_number[g] = *gn;
      else
        s.numeric_groups = false;
    }
    it->second.push_back(*v);
    if (s.numeric_groups && s.has_group) s.xs.push_back(s.group_number[g]), s.ys.push_back(*v);
  }
  if (s.has_group && s.numeric_groups)
    std::stable_sort(s.groups.begin(), s.groups.end(),
                     [&](const std::string& a, const std::string& b) { return s.group_number[a] < s.group_number[b]; });
  return s;
}

std::string Num(double v) { return ShortNumber(v, 4); }

std::string GroupName(const std::string& g) { return g.empty() ? "all values" : "group " + g; }

std::string NullsNote(std::size_t nulls) {
  return nulls ? " (" + std::to_string(nulls) + " NULL skipped)" : std::string();
}

std::string BoundsText(const ClaimSpec& c) {
  if (c.min && c.max) return "[" + Num(*c.min) + ", " + Num(*c.max) + "]";
  return c.min ? ">= " + Num(*c.min) : "<= " + Num(*c.max);
}

std::string RelationText(const ClaimSpec& c) {
  if (c.relation == "range") return "mean " + BoundsText(c);
  if (c.relation == "increasing") return "increasing (rho > 0)";
  if (c.relation == "decreasing") return "decreasing (rho < 0)";
  if (c.relation == "greater") return "A > B";
  return "A < B";
}

void Range(const ClaimSpec& c, const Sample& a, ClaimResult& r) {
  std::string fail, missing;
  for (const auto& g : a.groups) {
    const auto& v = a.values.at(g);
    ClaimMeasure m;
    m.group = g;
    m.n = v.size();
    if (v.size() < 2) {
      m.enough = false;
      m.estimate = v.front();
      if (missing.empty()) missing = GroupName(g) + " has 1 value; a confidence interval needs 2" + NullsNote(a.nulls);
    } else {
      const auto ci = analysis::MeanInterval(v);
      m.estimate = ci.estimate, m.low = ci.low, m.high = ci.high;
      if (fail.empty() && c.min && m.estimate < *c.min)
        fail = GroupName(g) + ": mean " + Num(m.estimate) + " is below min " + Num(*c.min);
      if (fail.empty() && c.max && m.estimate > *c.max)
        fail = GroupName(g) + ": mean " + Num(m.estimate) + " is above max " + Num(*c.max);
    }
    r.measures.push_back(m);
  }
  if (!fail.empty())
    r.status = ClaimStatus::kFail, r.why = fail;
  else if (!missing.empty())
    r.status = ClaimStatus::kMissing, r.why = missing;
  else
    r.status = ClaimStatus::kPass,
    r.why = (a.groups.size() == 1 ? std::string("the mean is ") : "every group's mean is ") +
            (c.min && c.max ? "in " : "") + BoundsText(c);
}

void Trend(const ClaimSpec& c, const Sample& a, ClaimResult& r) {
  if (!a.has_group) throw ClaimInputError("query: " + c.relation + " needs rows (group, value), found one column");
  if (!a.numeric_groups) {
    for (const auto& g : a.groups)
      if (!ParseNumber(g)) throw ClaimInputError("query: expected numbers in the group column, found \"" + g + "\"");
  }
  const std::size_t n = a.xs.size();
  ClaimMeasure m;
  m.group = "rho";
  m.n = n;
  if (a.groups.size() < 2 || n < 4) {
    m.enough = false;
    r.measures.push_back(m);
    r.status = ClaimStatus::kMissing;
    r.why = a.groups.size() < 2 ? "needs at least 2 groups, found " + std::to_string(a.groups.size())
                                : "needs 4 rows for an interval of rho, found " + std::to_string(n);
    r.why += NullsNote(a.nulls);
    return;
  }
  double rho = analysis::Spearman(a.xs, a.ys);
  if (std::isnan(rho)) rho = 0;  // every value equal: no monotonic trend (docs/claims.md)
  const auto ci = analysis::FisherInterval(rho, n);
  m.estimate = ci.estimate, m.low = ci.low, m.high = ci.high;
  r.measures.push_back(m);
  const bool up = c.relation == "increasing";
  const std::string side = up ? "above" : "below";
  if (up ? m.low > 0 : m.high < 0) {
    r.status = ClaimStatus::kPass;
    r.why = "rho's 95 % interval lies " + side + " 0";
  } else {
    r.status = ClaimStatus::kFail;
    r.why = "rho's 95 % interval [" + Num(m.low) + ", " + Num(m.high) + "] does not lie " + side + " 0";
  }
}

void Compare(const ClaimSpec& c, const Sample& a, const Sample& b, ClaimResult& r) {
  if (a.has_group != b.has_group)
    throw ClaimInputError("query and query_b must both return (group, value) or both (value), found " +
                          std::string(a.has_group ? "2 and 1 columns" : "1 and 2 columns"));
  std::vector<std::string> groups = a.groups;
  for (const auto& g : b.groups)
    if (!a.values.count(g)) groups.push_back(g);
  if (a.numeric_groups && b.numeric_groups && a.has_group)
    std::stable_sort(groups.begin(), groups.end(),
                     [](const std::string& x, const std::string& y) { return *ParseNumber(x) < *ParseNumber(y); });
  const bool greater = c.relation == "greater";
  std::string fail, missing;
  for (const auto& g : groups) {
    ClaimMeasure m;
    m.group = g;
    const auto ia = a.values.find(g), ib = b.values.find(g);
    m.n = ia == a.values.end() ? 0 : ia->second.size();
    m.n_b = ib == b.values.end() ? 0 : ib->second.size();
    if (m.n < 2 || m.n_b < 2) {
      m.enough = false;
      if (missing.empty())
        missing = GroupName(g) + " has " + std::to_string(m.n) + " values in query and " + std::to_string(m.n_b) +
                  " in query_b; an interval needs 2 on each side";
    } else {
      const auto w = analysis::WelchInterval(ia->second, ib->second);
      m.estimate = w.difference.estimate, m.low = w.difference.low, m.high = w.difference.high;
      if (fail.empty() && !(greater ? m.low > 0 : m.high < 0))
        fail = (g.empty() ? std::string() : GroupName(g) + ": ") + "the 95 % interval of A - B [" + Num(m.low) + ", " +
               Num(m.high) + "] does not lie " + (greater ? "above" : "below") + " 0";
    }
    r.measures.push_back(m);
  }
  const std::size_t nulls = a.nulls + b.nulls;
  if (!fail.empty())
    r.status = ClaimStatus::kFail, r.why = fail;
  else if (groups.empty())
    r.status = ClaimStatus::kMissing, r.why = "the queries returned no values" + NullsNote(nulls);
  else if (!missing.empty())
    r.status = ClaimStatus::kMissing, r.why = missing + NullsNote(nulls);
  else
    r.status = ClaimStatus::kPass, r.why = std::string("the 95 % interval of A - B lies ") +
                                           (greater ? "above" : "below") + " 0" +
                                           (groups.size() > 1 ? " in every group" : "");
}

ClaimResult Evaluate(data::ResultsDb& db, const ClaimSpec& c) {
  ClaimResult r;
  r.claim = c;
  try {
    const Sample a = ReadSample(db, c.query, "query");
    r.nulls = a.nulls;
    if (c.relation == "greater" || c.relation == "less") {
      const Sample b = ReadSample(db, c.query_b, "query_b");
      r.nulls += b.nulls;
      Compare(c, a, b, r);
    } else if (a.values.empty()) {
      r.status = ClaimStatus::kMissing;
      r.why = "the query returned no values" + NullsNote(a.nulls);
    } else if (c.relation == "range") {
      Range(c, a, r);
    } else {
      Trend(c, a, r);
    }
  } catch (const ClaimInputError& e) {
    r.status = ClaimStatus::kError;
    r.why = e.what();
    r.measures.clear();
  }
  return r;
}

}  // namespace

std::string ClaimStatusText(ClaimStatus s) {
  switch (s) {
    case ClaimStatus::kPass:
      return "PASS";
    case ClaimStatus::kFail:
      return "FAIL";
    case ClaimStatus::kMissing:
      return "MISSING";
    case ClaimStatus::kError:
      return "ERROR";
  }
  return "?";
}

std::vector<ClaimResult> EvaluateClaims(RunDir& dir, const std::vector<ClaimSpec>& claims) {
  std::vector<ClaimResult> out;
  for (const auto& c : claims) out.push_back(Evaluate(dir.db(), c));
  return out;
}

std::vector<ClaimResult> EvaluateClaims(const std::filesystem::path& dir, const std::vector<ClaimSpec>& claims) {
  RunDir run = RunDir::OpenReadOnly(dir);
  return EvaluateClaims(run, claims);
}

std::string MeasuredText(const ClaimResult& r) {
  std::vector<std::string> parts;
  const std::string& rel = r.claim.relation;
  for (const auto& m : r.measures) {
    const std::string ci = Num(m.estimate) + " [" + Num(m.low) + ", " + Num(m.high) + "]";
    if (rel == "range") {
      const std::string head = m.group.empty() ? "" : m.group + ": ";
      parts.push_back(head + (m.enough ? ci : Num(m.estimate)) + " (n " + std::to_string(m.n) + ")");
    } else if (rel == "increasing" || rel == "decreasing") {
      parts.push_back(m.enough ? "rho = " + ci + " (n " + std::to_string(m.n) + ")" : "rho: n " + std::to_string(m.n));
    } else {
      const std::string head = (m.group.empty() ? "" : m.group + ": ") + "A - B";
      const std::string n = "(n " + std::to_string(m.n) + ", " + std::to_string(m.n_b) + ")";
      parts.push_back(m.enough ? head + " = " + ci + " " + n : head + ": " + n);
    }
  }
  return Join(parts, "; ") + NullsNote(r.nulls);
}

DocTable ClaimTable(const std::vector<ClaimResult>& results) {
  DocTable t;
  t.header = {"claim", "source", "statement", "relation", "measured (95 % CI)", "result", "why"};
  for (const auto& r : results)
    t.rows.push_back({r.claim.name, r.claim.source, r.claim.statement, RelationText(r.claim), MeasuredText(r),
                      ClaimStatusText(r.status), r.why});
  return t;
}

std::string ClaimsJson(const std::vector<ClaimResult>& results) {
  std::string o = "[";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    const auto& c = r.claim;
    o += std::string(i ? ",\n " : "") + "{\"name\": " + JsonString(c.name) + ", \"source\": " + JsonString(c.source) +
         ", \"statement\": " + JsonString(c.statement) + ", \"relation\": " + JsonString(c.relation);
    if (c.min) o += ", \"min\": " + JsonNumber(*c.min);
    if (c.max) o += ", \"max\": " + JsonNumber(*c.max);
    o += ", \"result\": " + JsonString(ClaimStatusText(r.status)) + ", \"why\": " + JsonString(r.why) +
         ", \"nulls\": " + std::to_string(r.nulls) + ", \"measures\": [";
    for (std::size_t k = 0; k < r.measures.size(); ++k) {
      const auto& m = r.measures[k];
      o += std::string(k ? ", " : "") + "{\"group\": " + JsonString(m.group) + ", \"n\": " + std::to_string(m.n);
      if (c.relation == "greater" || c.relation == "less") o += ", \"n_b\": " + std::to_string(m.n_b);
      if (m.enough)
        o += ", \"estimate\": " + JsonNumber(m.estimate) + ", \"low\": " + JsonNumber(m.low) +
             ", \"high\": " + JsonNumber(m.high);
      else if (c.relation == "range")
        o += ", \"estimate\": " + JsonNumber(m.estimate);
      o += "}";
    }
    o += "]}";
  }
  return o + "]\n";
}

}  // namespace homeo::engine
