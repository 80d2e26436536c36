#include "homeo/report/pareto.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <numeric>
#include <set>

#include "homeo/data/storage_error.h"
#include "homeo/report/table_format.h"
#include "homeo/spec/spec.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

std::string CellJson(const Cell& c) {
  if (c.kind == data::CellKind::kNull) return "null";
  if (c.kind == data::CellKind::kInteger || c.kind == data::CellKind::kReal) return c.text;
  return JsonString(c.text);
}

std::string ObjectJson(const std::vector<std::string>& names, const std::vector<Cell>& cells) {
  std::string out = "{";
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i ? ", " : "") + JsonString(names[i]) + ": " + CellJson(cells[i]);
  return out + "}";
}

const char* SenseName(int sense) { return sense > 0 ? "max" : "min"; }

/// "model.kind = esn, robot.terrain.difficulty = 0.5" (or "all" without --by).
std::string GroupLabel(const std::vector<std::string>& by, const std::vector<Cell>& cells) {
  if (by.empty()) return "all points";
  std::vector<std::string> parts;
  for (std::size_t i = 0; i < by.size(); ++i)
    parts.push_back(by[i] + " = " + (cells[i].kind == data::CellKind::kNull ? "NULL" : cells[i].text));
  return Join(parts);
}

}  // namespace

void CheckSqlCondition(const std::string& where) {
  int depth = 0;
  for (std::size_t i = 0; i < where.size(); ++i) {
    const char c = where[i];
    if (c == '\'' || c == '"' || c == '`' || c == '[') {
      const char close = c == '[' ? ']' : c;
      const std::size_t end = where.find(close, i + 1);  // '' and "" inside just reopen
      if (end == std::string::npos)
        throw data::QueryError("condition \"" + where + "\": unterminated " + std::string(1, c));
      i = end;
    } else if (c == '-' && i + 1 < where.size() && where[i + 1] == '-') {
      throw data::QueryError("condition \"" + where + "\": no comments in a condition");
    } else if (c == '/' && i + 1 < where.size() && where[i + 1] == '*') {
      throw data::QueryError("condition \"" + where + "\": no comments in a condition");
    } else if (c == ';') {
      throw data::QueryError("condition \"" + where + "\": a condition, not statements (no ;)");
    } else if (c == '(') {
      ++depth;
    } else if (c == ')' && --depth < 0) {
      throw data::QueryError("condition \"" + where + "\": unbalanced parentheses");
    }
  }
  if (depth != 0) throw data::QueryError("condition \"" + where + "\": unbalanced parentheses");
}

ParetoResult ComputePareto(data::ResultsDb& db, const ParetoRequest& request) {
  ParetoResult res;
  res.request = request;
  auto& req = res.request;
  if (req.objectives.empty()) throw data::QueryError("give at least one objective (--max NAME or --min NAME)");
  if (!req.where.empty()) CheckSqlCondition(req.where);
  if (!req.reference.empty() && req.reference.size() != req.objectives.size())
    throw data::QueryError("--ref has " + std::to_string(req.reference.size()) + " values for " +
                           std::to_string(req.objectives.size()) + " objectives");

  // What the run has: parameter paths, and as candidates for objectives its metrics (the
  // metric_names table, which the results view's metric columns come from) and the trials'
  // numeric bookkeeping columns.
  std::vector<std::string> params;
  for (const auto& r : db.Query("SELECT DISTINCT path FROM parameters ORDER BY path").rows) params.push_back(*r[0]);
  std::vector<std::string> numeric = {"wall_time", "steps"};
  for (const auto& r : db.Query("SELECT name FROM metric_names ORDER BY name").rows) numeric.push_back(*r[0]);
  auto check = [&](const std::string& name, const std::vector<std::string>& allowed, const char* what,
                   const char* list) {
    if (std::find(allowed.begin(), allowed.end(), name) != allowed.end()) return;
    throw data::QueryError("\"" + name + "\" is not " + what + " of this run" + Suggest(name, allowed) + "; " + list +
                           ": " + Join(allowed));
  };
  std::set<std::string> seen;
  for (const auto& o : req.objectives) {
    check(o.name, numeric, "a metric", "metrics and other numeric columns");
    if (!seen.insert(o.name).second) throw data::QueryError("objective \"" + o.name + "\" is given twice");
  }
  for (const auto* list : {&req.by, &req.over})
    for (const auto& p : *list) {
      check(p, params, "a parameter", "parameters");
      if (!seen.insert(p).second)
        throw data::QueryError("\"" + p + "\" is given twice in --by, --over or the objectives");
    }

  // One query: every parameter (to find what varies), then the objectives.
  std::string sql = "SELECT ";
  for (const auto& p : params) sql += QuoteIdent(p) + ", ";
  for (std::size_t k = 0; k < req.objectives.size(); ++k)
    sql += QuoteIdent(req.objectives[k].name) + (k + 1 < req.objectives.size() ? ", " : "");
  sql += " FROM results WHERE status = 'done'";
  if (!req.where.empty()) sql += " AND (" + req.where + ")";
  const auto t = db.Query(sql);
  res.trials = t.rows.size();
  auto col = [&](const std::string& p) {
    return static_cast<std::size_t>(std::find(params.begin(), params.end(), p) - params.begin());
  };
  auto cell = [&](std::size_t row, std::size_t c) { return Cell{t.rows[row][c].value_or(""), t.kinds[row][c]}; };
  // Only trials with a value of every objective enter the analysis; the others are counted.
  const std::size_t nobj = req.objectives.size();
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    bool complete = true;
    for (std::size_t k = 0; k < nobj; ++k) {
      const std::size_t c = params.size() + k;
      if (t.kinds[r][c] == data::CellKind::kText)
        throw data::QueryError("objective \"" + req.objectives[k].name + "\" has the non-numeric value \"" +
                               *t.rows[r][c] + "\" (trial row " + std::to_string(r + 1) + ")");
      complete = complete && t.kinds[r][c] != data::CellKind::kNull;
    }
    if (complete)
      rows.push_back(r);
    else
      ++res.left_out_trials;
  }
  if (req.over.empty()) {
    for (const auto& p : params) {
      if (std::find(req.by.begin(), req.by.end(), p) != req.by.end()) continue;
      if (!req.candidates.empty() && std::find(req.candidates.begin(), req.candidates.end(), p) == req.candidates.end())
        continue;
      // Two values, NULL aside: a path that only some kinds have (NULL elsewhere) is not swept.
      std::set<std::pair<std::string, data::CellKind>> values;
      for (std::size_t i = 0; i < rows.size() && values.size() < 2; ++i) {
        const Cell c = cell(rows[i], col(p));
        if (c.kind != data::CellKind::kNull) values.insert({c.text, c.kind});
      }
      if (values.size() > 1) req.over.push_back(p);
    }
  }

  // Group → point → the objectives' values, in the order the view lists the trials.
  struct Acc {
    std::vector<Cell> over;
    std::size_t trials = 0;
    std::vector<std::vector<double>> values;
  };
  struct GroupAcc {
    std::vector<Cell> by;
    std::vector<Acc> points;
    std::map<std::string, std::size_t> index;
  };
  std::vector<GroupAcc> groups;
  std::map<std::string, std::size_t> group_index;
  auto key_of = [](const std::vector<Cell>& cells) {
    std::string k;
    for (const auto& c : cells) k += std::string(1, static_cast<char>(c.kind)) + c.text + '\x1f';
    return k;
  };
  for (const std::size_t r : rows) {
    std::vector<Cell> by, over;
    for (const auto& p : req.by) by.push_back(cell(r, col(p)));
    for (const auto& p : req.over) over.push_back(cell(r, col(p)));
    auto [git, gnew] = group_index.try_emplace(key_of(by), groups.size());
    if (gnew) groups.push_back({by, {}, {}});
    GroupAcc& g = groups[git->second];
    auto [pit, pnew] = g.index.try_emplace(key_of(over), g.points.size());
    if (pnew) g.points.push_back({over, 0, std::vector<std::vector<double>>(nobj)});
    Acc& a = g.points[pit->second];
    ++a.trials;
    for (std::size_t k = 0; k < nobj; ++k) a.values[k].push_back(std::stod(*t.rows[r][params.size() + k]));
  }

  // Aggregate.
  analysis::Senses senses;
  for (const auto& o : req.objectives) senses.push_back(o.sense);
  std::vector<std::vector<std::vector<double>>> means;  // per group, per point: the objectives' means
  std::vector<std::vector<double>> all_means;
  for (auto& g : groups) {
    ParetoGroup out;
    out.by = g.by;
    means.emplace_back();
    for (auto& a : g.points) {
      ParetoPoint p;
      p.over = a.over;
      p.trials = a.trials;
      std::vector<double> m;
      for (std::size_t k = 0; k < nobj; ++k) {
        p.objective.push_back(analysis::Summarise(a.values[k]));
        m.push_back(p.objective.back().mean);
      }
      means.back().push_back(m);
      all_means.push_back(std::move(m));
      out.points.push_back(std::move(p));
    }
    res.groups.push_back(std::move(out));
  }
  if (req.reference.empty() && !all_means.empty()) {
    req.reference = analysis::DerivedReference(all_means, senses);
    res.derived_reference = true;
  }
  for (std::size_t gi = 0; gi < res.groups.size(); ++gi) {
    ParetoGroup& g = res.groups[gi];
    const auto& gm = means[gi];
    for (const auto& m : gm)
      for (std::size_t k = 0; k < nobj; ++k)
        if (!(senses[k] * (m[k] - req.reference[k]) > 0)) {
          ++res.beyond_reference;
          break;
        }
    const auto ranks = analysis::ParetoRanks(gm, senses);
    for (std::size_t i = 0; i < ranks.size(); ++i) g.points[i].rank = ranks[i];
    g.front = static_cast<std::size_t>(std::count(ranks.begin(), ranks.end(), 1));
    g.hypervolume = analysis::Hypervolume(gm, senses, req.reference);
    std::stable_sort(g.points.begin(), g.points.end(), [&](const ParetoPoint& a, const ParetoPoint& b) {
      if (a.rank != b.rank) return a.rank < b.rank;
      return senses[0] * a.objective[0].mean > senses[0] * b.objective[0].mean;
    });
  }
  return res;
}

std::string ParetoAnalysisName(const ParetoResult& r) {
  std::vector<std::string> obj;
  for (const auto& o : r.request.objectives) obj.push_back(std::string(SenseName(o.sense)) + " " + o.name);
  std::string name = Join(obj);
  if (!r.request.by.empty()) name += " by " + Join(r.request.by);
  if (!r.request.over.empty()) name += " over " + Join(r.request.over);
  if (!r.request.where.empty()) name += " where " + r.request.where;
  return name;
}

std::vector<data::ParetoRow> ParetoRows(const ParetoResult& r) {
  std::vector<data::ParetoRow> rows;
  for (const auto& g : r.groups) {
    const std::string group = ObjectJson(r.request.by, g.by);
    for (const auto& p : g.points) {
      const std::string point = ObjectJson(r.request.over, p.over);
      for (std::size_t k = 0; k < r.request.objectives.size(); ++k) {
        const auto& s = p.objective[k];
        rows.push_back({group, point, r.request.objectives[k].name, SenseName(r.request.objectives[k].sense), p.rank,
                        static_cast<std::int64_t>(p.trials), static_cast<std::int64_t>(s.n), s.mean, s.sd, s.ci95,
                        r.request.reference[k], g.hypervolume});
      }
    }
  }
  return rows;
}

void PrintPareto(const ParetoResult& r, const std::string& format, std::ostream& out) {
  const auto& req = r.request;
  const std::size_t nobj = req.objectives.size();
  if (format == "json") {
    out << "{\"objectives\": [";
    for (std::size_t k = 0; k < nobj; ++k)
      out << (k ? ", " : "") << "{\"name\": " << JsonString(req.objectives[k].name) << ", \"sense\": \""
          << SenseName(req.objectives[k].sense) << "\"}";
    auto names = [&](const std::vector<std::string>& v) {
      std::string s = "[";
      for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + JsonString(v[i]);
      return s + "]";
    };
    out << "],\n \"by\": " << names(req.by) << ", \"over\": " << names(req.over) << ",\n \"reference\": [";
    for (std::size_t k = 0; k < req.reference.size(); ++k) out << (k ? ", " : "") << JsonNumber(req.reference[k]);
    out << "], \"reference_derived\": " << (r.derived_reference ? "true" : "false") << ", \"trials\": " << r.trials
        << ", \"left_out_trials\": " << r.left_out_trials << ", \"beyond_reference\": " << r.beyond_reference
        << ",\n \"groups\": [";
    for (std::size_t gi = 0; gi < r.groups.size(); ++gi) {
      const auto& g = r.groups[gi];
      out << (gi ? ",\n  " : "\n  ") << "{\"by\": " << ObjectJson(req.by, g.by) << ", \"front\": " << g.front
          << ", \"hypervolume\": " << JsonNumber(g.hypervolume) << ", \"points\": [";
      for (std::size_t pi = 0; pi < g.points.size(); ++pi) {
        const auto& p = g.points[pi];
        out << (pi ? ",\n   " : "\n   ") << "{\"over\": " << ObjectJson(req.over, p.over) << ", \"rank\": " << p.rank
            << ", \"trials\": " << p.trials;
        for (std::size_t k = 0; k < nobj; ++k) {
          const auto& s = p.objective[k];
          out << ", " << JsonString(req.objectives[k].name) << ": {\"mean\": " << JsonNumber(s.mean)
              << ", \"sd\": " << JsonNumber(s.sd) << ", \"ci95\": " << JsonNumber(s.ci95) << ", \"n\": " << s.n << "}";
        }
        out << "}";
      }
      out << "]}";
    }
    out << "]}\n";
    return;
  }
  // Table and CSV share the columns; the table shows fewer digits and one block per group.
  data::ResultsDb::Table t;
  const bool csv = format == "csv";
  if (csv)
    for (const auto& b : req.by) t.columns.push_back(b);
  for (const auto& o : req.over) t.columns.push_back(o);
  t.columns.push_back("rank");
  t.columns.push_back("trials");
  for (const auto& o : req.objectives) {
    if (csv) {
      for (const char* s : {"_mean", "_sd", "_ci95", "_n"}) t.columns.push_back(o.name + s);
    } else {
      t.columns.push_back(o.name + " mean");
      t.columns.push_back("± ci95");
      t.columns.push_back("n");
    }
  }
  if (csv) t.columns.push_back("hypervolume");
  auto add_rows = [&](const ParetoGroup& g, data::ResultsDb::Table& tab) {
    for (const auto& p : g.points) {
      std::vector<std::optional<std::string>> row;
      auto push = [&](const Cell& c) {
        row.push_back(c.kind == data::CellKind::kNull ? std::nullopt : std::optional<std::string>(c.text));
      };
      if (csv)
        for (const auto& c : g.by) push(c);
      for (const auto& c : p.over) push(c);
      row.push_back(std::to_string(p.rank));
      row.push_back(std::to_string(p.trials));
      for (const auto& s : p.objective) {
        if (csv) {
          row.push_back(JsonNumber(s.mean));
          row.push_back(JsonNumber(s.sd));
          row.push_back(JsonNumber(s.ci95));
        } else {
          row.push_back(ShortNumber(s.mean, 6));
          row.push_back(ShortNumber(s.ci95, 6));
        }
        row.push_back(std::to_string(s.n));
      }
      if (csv) row.push_back(JsonNumber(g.hypervolume));
      tab.kinds.emplace_back(row.size(), data::CellKind::kText);
      tab.rows.push_back(std::move(row));
    }
  };
  std::string ref;
  for (std::size_t k = 0; k < req.reference.size(); ++k)
    ref += (k ? ", " : "") + req.objectives[k].name + " " + ShortNumber(req.reference[k], 6);
  const std::string ref_note =
      r.derived_reference ? " (derived: 10 % of the range beyond the worst point; --ref sets it)" : "";
  if (csv) {
    for (const auto& g : r.groups) add_rows(g, t);
    PrintTable(t, "csv", out);
    return;
  }
  std::size_t points = 0;
  for (const auto& g : r.groups) points += g.points.size();
  std::vector<std::string> obj;
  for (const auto& o : req.objectives) obj.push_back(std::string(SenseName(o.sense)) + " " + o.name);
  out << "pareto: " << Join(obj) << "; " << r.trials - r.left_out_trials << " done trials at " << points
      << (points == 1 ? " point" : " points") << " in " << r.groups.size()
      << (r.groups.size() == 1 ? " group" : " groups") << "\n";
  out << "over: " << (req.over.empty() ? "(nothing varies)" : Join(req.over)) << "\n";
  if (!req.by.empty()) out << "by: " << Join(req.by) << "\n";
  if (r.left_out_trials)
    out << "left out: " << r.left_out_trials << " done trials without a value of every objective\n";
  if (!req.reference.empty()) out << "reference: " << ref << ref_note << "\n";
  if (r.beyond_reference)
    out << "note: " << r.beyond_reference << " of " << points << " points are not better than the reference in every "
        << "objective and add no hypervolume\n";
  for (const auto& g : r.groups) {
    out << "\n"
        << GroupLabel(req.by, g.by) << ": " << g.points.size() << (g.points.size() == 1 ? " point, " : " points, ")
        << g.front << " on the front, hypervolume " << ShortNumber(g.hypervolume, 6) << "\n";
    data::ResultsDb::Table tab;
    tab.columns = t.columns;
    add_rows(g, tab);
    PrintTable(tab, "table", out);
  }
}

ParetoResult ComputeParetoOf(RunDir& dir, ParetoRequest request) {
  try {
    // A default --over comes from what the run's spec sweeps (not from per-kind defaults).
    if (request.over.empty()) request.candidates = SweptPaths(dir.StoredSpec());
  } catch (const SpecError&) {
    // An unreadable stored spec: fall back to every parameter that varies.
  }
  ParetoResult r = ComputePareto(dir.db(), request);
  if (r.groups.empty())
    throw ParetoError(
        "pareto: no done trial has a value of every objective" +
        (r.trials ? "" : " (no done trials" + std::string(request.where.empty() ? "" : " match --where") + ")"));
  return r;
}

std::size_t StorePareto(const RunDir& dir, const ParetoResult& r, const std::string& name) {
  try {
    auto db = dir.OpenWriterConnection();
    const auto rows = ParetoRows(r);
    db.ReplacePareto(name, rows);
    return rows.size();
  } catch (const data::StorageError& e) {
    throw data::StorageError("cannot store the fronts in " + dir.Results().string() + ": " + e.what() +
                             " (--no-store leaves the run directory untouched)");
  }
}

}  // namespace homeo::engine
