#include "homeo/spec/spec.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "homeo/core/build_info.h"
#include "homeo/core/rng.h"
#include "homeo/kinds/registry.h"
#include "homeo/spec/schema.h"

namespace homeo::engine {

std::string SourceLoc::Str() const { return file + ":" + std::to_string(line) + ":" + std::to_string(column); }

namespace {

[[noreturn]] void Fail(const SourceLoc& loc, const std::string& path, const std::string& msg) {
  throw SpecError(loc.Str() + ": " + (path.empty() ? "" : path + ": ") + msg);
}

SourceLoc Loc(const std::string& file, const toml::source_region& r) {
  return {file, static_cast<int>(r.begin.line), static_cast<int>(r.begin.column)};
}

std::size_t Levenshtein(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string Found(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::boolean:
      return std::string("boolean ") + (n.as_boolean()->get() ? "true" : "false");
    case toml::node_type::integer:
      return "integer " + std::to_string(n.as_integer()->get());
    case toml::node_type::floating_point:
      return "float " + ValueText(Value{n.as_floating_point()->get()});
    case toml::node_type::string:
      return "string \"" + n.as_string()->get() + "\"";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    default:
      return "a date/time";
  }
}

/// Converts a scalar TOML node into a Value (finite numbers only).
Value ToValue(const toml::node& n, const SourceLoc& loc, const std::string& path) {
  if (auto b = n.as_boolean()) return Value{b->get()};
  if (auto i = n.as_integer()) return Value{i->get()};
  if (auto d = n.as_floating_point()) {
    if (!std::isfinite(d->get())) Fail(loc, path, "expected a finite number, found " + Found(n));
    return Value{d->get()};
  }
  if (auto s = n.as_string()) return Value{s->get()};
  Fail(loc, path, "expected a boolean, number or string, found " + Found(n));
}

std::string ValueFound(const Value& v) {
  if (std::holds_alternative<bool>(v)) return "boolean " + ValueText(v);
  if (std::holds_alternative<std::int64_t>(v)) return "integer " + ValueText(v);
  if (std::holds_alternative<double>(v)) return "float " + ValueText(v);
  return "string " + ValueText(v);
}

/// Checks a value against a field definition; returns the value converted to the field's type.
Value CheckValue(const FieldDef& f, const Value& v, const SourceLoc& loc) {
  auto range_fail = [&](double x) {
    (void)x;
    std::string lo =
        f.type == FieldType::kInt ? std::to_string(static_cast<long long>(f.min)) : ValueText(Value{f.min});
    std::string hi =
        f.type == FieldType::kInt ? std::to_string(static_cast<long long>(f.max)) : ValueText(Value{f.max});
    Fail(loc, f.path, "expected a value in [" + lo + ", " + hi + "], found " + ValueFound(v));
  };
  switch (f.type) {
    case FieldType::kBool:
      if (!std::holds_alternative<bool>(v)) Fail(loc, f.path, "expected a boolean, found " + ValueFound(v));
      return v;
    case FieldType::kInt: {
      if (!std::holds_alternative<std::int64_t>(v)) Fail(loc, f.path, "expected an integer, found " + ValueFound(v));
      const double x = static_cast<double>(std::get<std::int64_t>(v));
      if (f.has_range && (x < f.min || x > f.max)) range_fail(x);
      return v;
    }
    case FieldType::kReal: {
      double x;
      if (auto d = std::get_if<double>(&v))
        x = *d;
      else if (auto i = std::get_if<std::int64_t>(&v))
        x = static_cast<double>(*i);
      else
        Fail(loc, f.path, "expected a number, found " + ValueFound(v));
      if (f.has_range && (x < f.min || x > f.max)) range_fail(x);
      return Value{x};
    }
    case FieldType::kString:
      if (!std::holds_alternative<std::string>(v)) Fail(loc, f.path, "expected a string, found " + ValueFound(v));
      return v;
    case FieldType::kChoice: {
      const auto* s = std::get_if<std::string>(&v);
      if (!s || std::find(f.choices.begin(), f.choices.end(), *s) == f.choices.end()) {
        std::string list;
        for (const auto& c : f.choices) list += (list.empty() ? "" : ", ") + std::string("\"") + c + "\"";
        Fail(loc, f.path,
             "expected one of " + list + ", found " + ValueFound(v) + (s ? Suggest(*s, f.choices) : std::string()));
      }
      return v;
    }
  }
  return v;
}

bool IsParamSection(const std::string& s) { return s == "robot" || s == "controller" || s == "model" || s == "task"; }

/// Flattens a parameter section table into dotted assignments.
void Flatten(const toml::table& t, const std::string& prefix, const std::string& file, std::vector<Assignment>& out) {
  for (auto&& [k, v] : t) {
    const std::string path = prefix + std::string(k.str());
    const SourceLoc loc = Loc(file, k.source());
    if (auto sub = v.as_table()) {
      Flatten(*sub, path + ".", file, out);
      continue;
    }
    if (v.is_array()) Fail(loc, path, "expected a single value, found an array (sweep it under [sweep.grid])");
    const SourceLoc vloc = Loc(file, v.source());
    out.push_back({path, ToValue(v, vloc, path), loc, vloc});
  }
}

/// Every known parameter path (of every kind), for suggestions.
std::vector<std::string> AllPaths() {
  std::vector<std::string> out;
  const auto schema = GetSchema();  // keeps this schema alive while we read it
  for (const auto& s : schema->sections) {
    out.push_back(s.name + ".kind");
    for (const auto& f : s.fields) out.push_back(f.path);
  }
  return out;
}

/// Checks that a path names some parameter (of some kind); sweeps over nothing are errors.
void CheckPathExists(const std::string& path, const SourceLoc& loc) {
  const auto dot = path.find('.');
  const std::string sec = path.substr(0, dot);
  if (sec == "study") Fail(loc, path, "study settings cannot be set or swept here; set them in [study]");
  if (!IsParamSection(sec) || dot == std::string::npos)
    Fail(loc, path,
         "expected a parameter path starting with robot., controller. or model., found \"" + path + "\"" +
             Suggest(path, AllPaths()));
  const auto all = AllPaths();
  if (std::find(all.begin(), all.end(), path) == all.end()) Fail(loc, path, "unknown parameter" + Suggest(path, all));
}

std::vector<SweepAxis> ParseAxes(const toml::node& node, const std::string& where, const std::string& file) {
  std::vector<SweepAxis> axes;
  auto t = node.as_table();
  if (!t) Fail(Loc(file, node.source()), where, "expected a table of parameter path = [values], found " + Found(node));
  for (auto&& [k, v] : *t) {
    SweepAxis ax;
    ax.path = std::string(k.str());
    ax.loc = Loc(file, k.source());
    if (v.is_table()) {
      // Allow [sweep.grid.controller] eps_c = [...]: nested tables join into dotted paths.
      Fail(ax.loc, where + "." + ax.path,
           "expected a list of values; write the full path as a quoted key, e.g. \"controller.eps_c\" = [...]");
    }
    CheckPathExists(ax.path, ax.loc);
    auto arr = v.as_array();
    if (!arr) Fail(Loc(file, v.source()), ax.path, "expected a list of values, found " + Found(v));
    if (arr->empty()) Fail(Loc(file, v.source()), ax.path, "expected a non-empty list of values, found an empty list");
    std::set<std::string> seen;
    for (auto&& e : *arr) {
      const SourceLoc eloc = Loc(file, e.source());
      Value val = ToValue(e, eloc, ax.path);
      const std::string canon = ValueText(val);
      if (!seen.insert(canon).second) Fail(eloc, ax.path, "duplicated sweep value " + canon);
      ax.values.push_back({ax.path, std::move(val), eloc, eloc});
    }
    axes.push_back(std::move(ax));
  }
  return axes;
}

void CheckZip(const std::vector<SweepAxis>& zip, const std::string& where) {
  for (const auto& ax : zip)
    if (ax.values.size() != zip.front().values.size())
      Fail(ax.loc, ax.path,
           "expected " + std::to_string(zip.front().values.size()) + " values like \"" + zip.front().path + "\" in " +
               where + ", found " + std::to_string(ax.values.size()));
}

void CheckNoRepeat(const std::vector<const std::vector<SweepAxis>*>& groups) {
  std::set<std::string> seen;
  for (const auto* g : groups)
    for (const auto& ax : *g)
      if (!seen.insert(ax.path).second) Fail(ax.loc, ax.path, "swept twice (in grid and zip, or twice in one sweep)");
}

Variant ParseVariant(const toml::table& t, const std::string& file, std::size_t index) {
  Variant v;
  v.loc = Loc(file, t.source());
  v.name = "variant " + std::to_string(index + 1);
  const std::string where = "sweep.variants[" + std::to_string(index) + "]";
  for (auto&& [k, node] : t) {
    const std::string key(k.str());
    const SourceLoc loc = Loc(file, k.source());
    if (key == "name") {
      if (!node.is_string()) Fail(loc, where + ".name", "expected a string, found " + Found(node));
      v.name = node.as_string()->get();
    } else if (key == "set") {
      auto st = node.as_table();
      if (!st) Fail(loc, where + ".set", "expected a table of parameter path = value, found " + Found(node));
      for (auto&& [pk, pv] : *st) {
        const std::string path(pk.str());
        const SourceLoc ploc = Loc(file, pk.source());
        if (pv.is_table())
          Fail(ploc, where + ".set." + path,
               "expected a parameter path = value; write the full path as a quoted key, e.g. \"robot.kind\" = "
               "\"toy1d\"");
        CheckPathExists(path, ploc);
        if (pv.is_array() || pv.is_table()) Fail(ploc, path, "expected a single value, found " + Found(pv));
        const SourceLoc vloc = Loc(file, pv.source());
        v.set.push_back({path, ToValue(pv, vloc, path), ploc, vloc});
      }
    } else if (key == "grid") {
      v.grid = ParseAxes(node, where + ".grid", file);
    } else if (key == "zip") {
      v.zip = ParseAxes(node, where + ".zip", file);
      CheckZip(v.zip, where + ".zip");
    } else {
      Fail(loc, where + "." + key, "unknown key" + Suggest(key, {"name", "set", "grid", "zip"}));
    }
  }
  return v;
}

void ParseStudy(const toml::table& t, const std::string& file, StudySettings& s, bool& has_name) {
  const auto schema = GetSchema();
  const auto& defs = schema->study;
  std::vector<std::string> names;
  for (const auto& f : defs) names.push_back(f.path.substr(6));
  for (auto&& [k, node] : t) {
    const std::string key(k.str());
    const std::string path = "study." + key;
    const SourceLoc loc = Loc(file, k.source());
    const FieldDef* def = nullptr;
    for (const auto& f : defs)
      if (f.path == path) def = &f;
    if (!def) Fail(loc, path, "unknown key" + Suggest(key, names));
    if (node.is_table() || node.is_array())
      Fail(Loc(file, node.source()), path, "expected a single value, found " + Found(node));
    const SourceLoc vloc = Loc(file, node.source());
    const Value v = CheckValue(*def, ToValue(node, vloc, path), vloc);
    if (key == "name") {
      s.name = std::get<std::string>(v);
      has_name = true;
      const bool ok = !s.name.empty() && s.name.size() <= 100 && s.name[0] != '.' &&
                      std::all_of(s.name.begin(), s.name.end(),
                                  [](unsigned char c) { return std::isalnum(c) || c == '_' || c == '-' || c == '.'; });
      if (!ok)
        Fail(vloc, path,
             "expected a name of letters, digits, '_', '-' and '.' (not starting with '.'), found string \"" + s.name +
                 "\"");
    } else if (key == "description")
      s.description = std::get<std::string>(v);
    else if (key == "seed")
      s.seed = std::get<std::int64_t>(v);
    else if (key == "repetitions")
      s.repetitions = std::get<std::int64_t>(v);
    else if (key == "duration")
      s.duration = std::get<double>(v);
    else if (key == "warmup")
      s.warmup = std::get<double>(v);
    else if (key == "record_every")
      s.record_every = std::get<std::int64_t>(v);
    else if (key == "snapshot_every")
      s.snapshot_every = std::get<std::int64_t>(v);
  }
  if (s.warmup >= s.duration || std::llround(s.warmup / 0.01) >= std::llround(s.duration / 0.01)) {
    SourceLoc loc = Loc(file, t.source());
    if (auto w = t.get("warmup")) loc = Loc(file, w->source());
    Fail(loc, "study.warmup",
         "expected a warm-up shorter than study.duration = " + ValueText(Value{s.duration}) + ", found " +
             ValueText(Value{s.warmup}));
  }
}

/// A trajectory series reference: "t", "dataset" or "dataset[i]" / "dataset[i,j]" (snapshots).
bool IsSeriesRef(const std::string& s) {
  if (s.empty()) return false;
  const auto open = s.find('[');
  const std::string name = s.substr(0, open);
  if (name.empty() ||
      !std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isalnum(c) || c == '_' || c == '/'; }))
    return false;
  if (open == std::string::npos) return true;
  if (s.back() != ']') return false;
  const std::string idx = s.substr(open + 1, s.size() - open - 2);
  int commas = 0;
  std::size_t digits = 0;
  for (char c : idx) {
    if (c == ',')
      ++commas, digits = 0;
    else if (!std::isdigit(static_cast<unsigned char>(c)) || ++digits > 6)
      return false;
  }
  return !idx.empty() && commas <= 1 && idx.front() != ',' && idx.back() != ',';
}

/// Names a plot may use outside path plots: parameters, metrics and numeric trial columns.
std::vector<std::string> ResultColumns() {
  std::vector<std::string> out = AllPaths();
  for (const auto& kind : RobotKinds())
    for (const auto& m : MetricNames(*kind))
      if (std::find(out.begin(), out.end(), m) == out.end()) out.push_back(m);
  for (const auto& m : LearningMetricNames()) out.push_back(m);
  for (const char* c : {"wall_time", "steps", "repetition"}) out.push_back(c);
  return out;
}

PlotSpec ParsePlot(const toml::table& t, const std::string& file, std::size_t index);

void ParseReport(const toml::table& t, const std::string& file, ReportSettings& r) {
  bool defaults_set = false;
  for (auto&& [k, node] : t) {
    const std::string key(k.str());
    const SourceLoc loc = Loc(file, k.source());
    if (key == "defaults") {
      auto b = node.as_boolean();
      if (!b) Fail(Loc(file, node.source()), "report.defaults", "expected a boolean, found " + Found(node));
      r.defaults = b->get();
      defaults_set = true;
    } else if (key == "plot") {
      auto arr = node.as_array();
      if (!arr || !arr->is_array_of_tables())
        Fail(loc, "report.plot", "expected an array of tables ([[report.plot]]), found " + Found(node));
      for (std::size_t i = 0; i < arr->size(); ++i) r.plots.push_back(ParsePlot(*arr->get(i)->as_table(), file, i));
    } else {
      Fail(loc, "report." + key, "unknown key" + Suggest(key, {"defaults", "plot"}));
    }
  }
  if (!defaults_set) r.defaults = r.plots.empty();
}

PlotSpec ParsePlot(const toml::table& t, const std::string& file, std::size_t index) {
  PlotSpec p;
  p.loc = Loc(file, t.source());
  const std::string where = "report.plot[" + std::to_string(index) + "]";
  static const std::vector<std::string> keys = {"kind",  "x",     "y",       "z",       "group", "aggregate", "where",
                                                "trial", "title", "x_sense", "y_sense", "log_x", "log_y",     "cells"};
  auto text = [&](const toml::node& n, const std::string& path) {
    auto s = n.as_string();
    if (!s) Fail(Loc(file, n.source()), path, "expected a string, found " + Found(n));
    return s->get();
  };
  auto list = [&](const toml::node& n, const std::string& path) {
    std::vector<std::string> out;
    if (auto a = n.as_array()) {
      if (a->empty()) Fail(Loc(file, n.source()), path, "expected at least one name, found an empty list");
      for (const auto& e : *a) out.push_back(text(e, path));
    } else {
      out.push_back(text(n, path));
    }
    return out;
  };
  std::map<std::string, SourceLoc> at;
  for (auto&& [k, node] : t) {
    const std::string key(k.str());
    const std::string path = where + "." + key;
    at[key] = Loc(file, node.source());
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      Fail(Loc(file, k.source()), path, "unknown key" + Suggest(key, keys));
    if (key == "y" || key == "group") {
      (key == "y" ? p.y : p.group) = list(node, path);
    } else if (key == "log_x" || key == "log_y" || key == "cells") {
      auto b = node.as_boolean();
      if (!b) Fail(at[key], path, "expected a boolean, found " + Found(node));
      (key == "log_x" ? p.log_x : key == "log_y" ? p.log_y : p.cells) = b->get();
    } else {
      const std::string v = text(node, path);
      if (key == "kind")
        p.kind = v;
      else if (key == "x")
        p.x = v;
      else if (key == "z")
        p.z = v;
      else if (key == "aggregate")
        p.aggregate = v;
      else if (key == "where")
        p.where = v;
      else if (key == "trial")
        p.trial = v;
      else if (key == "title")
        p.title = v;
      else if (key == "x_sense")
        p.x_sense = v;
      else if (key == "y_sense")
        p.y_sense = v;
    }
  }
  static const std::vector<std::string> kinds = {"line", "scatter", "pareto", "heatmap", "path"};
  if (p.kind.empty())
    Fail(p.loc, where + ".kind", "required key is missing (one of line, scatter, pareto, heatmap, path)");
  if (std::find(kinds.begin(), kinds.end(), p.kind) == kinds.end())
    Fail(at["kind"], where + ".kind",
         "expected one of line, scatter, pareto, heatmap, path, found string \"" + p.kind + "\"" +
             Suggest(p.kind, kinds));
  if (p.x.empty()) Fail(p.loc, where + ".x", "required key is missing");
  if (p.y.empty()) Fail(p.loc, where + ".y", "required key is missing");
  if (p.kind != "path" && p.y.size() > 1)
    Fail(at["y"], where + ".y", "expected one name (several series are for path plots), found an array");
  if (p.kind == "heatmap" && p.z.empty()) Fail(p.loc, where + ".z", "required key is missing for a heatmap");
  if (p.kind != "heatmap" && !p.z.empty()) Fail(at["z"], where + ".z", "only heatmaps have z");
  if (p.aggregate != "mean" && p.aggregate != "median" && p.aggregate != "none")
    Fail(at["aggregate"], where + ".aggregate",
         "expected one of mean, median, none, found string \"" + p.aggregate + "\"");
  for (const auto* s : {&p.x_sense, &p.y_sense})
    if (*s != "min" && *s != "max")
      Fail(at[s == &p.x_sense ? "x_sense" : "y_sense"], where + (s == &p.x_sense ? ".x_sense" : ".y_sense"),
           "expected \"min\" or \"max\", found string \"" + *s + "\"");
  if (p.kind == "heatmap" && p.aggregate == "none")
    Fail(at["aggregate"], where + ".aggregate",
         "expected mean or median for a heatmap (one value per cell), found string \"none\"");
  if (p.kind != "path" && (!p.trial.empty() || p.cells))
    Fail(at[p.cells ? "cells" : "trial"], where + (p.cells ? ".cells" : ".trial"), "only path plots have this key");
  const auto columns = ResultColumns();
  auto check_column = [&](const std::string& name, const std::string& key) {
    if (std::find(columns.begin(), columns.end(), name) == columns.end())
      Fail(at[key], where + "." + key,
           "expected a parameter path or metric, found string \"" + name + "\"" + Suggest(name, columns));
  };
  if (p.kind == "path") {
    for (const auto& s : p.y)
      if (!IsSeriesRef(s))
        Fail(at["y"], where + ".y",
             "expected a trajectory series like \"x[0]\", \"world/theta\" or \"controller/C[0,0]\", found string \"" +
                 s + "\"");
    if (!IsSeriesRef(p.x))
      Fail(at["x"], where + ".x",
           "expected \"t\" or a trajectory series like \"pose[0]\", found string \"" + p.x + "\"");
  } else {
    check_column(p.x, "x");
    check_column(p.y[0], "y");
    if (!p.z.empty()) check_column(p.z, "z");
  }
  for (const auto& g : p.group) {
    const auto all = AllPaths();
    if (std::find(all.begin(), all.end(), g) == all.end())
      Fail(at["group"], where + ".group", "expected a parameter path, found string \"" + g + "\"" + Suggest(g, all));
  }
  return p;
}

/// One [[claim]] table (docs/claims.md). The SQL can only be checked against a run (homeo check).
ClaimSpec ParseClaim(const toml::table& t, const std::string& file, std::size_t index) {
  ClaimSpec c;
  c.loc = Loc(file, t.source());
  const std::string where = "claim[" + std::to_string(index) + "]";
  const auto schema = GetSchema();
  std::vector<std::string> keys;
  for (const auto& k : schema->claim) keys.push_back(k.key);
  std::map<std::string, SourceLoc> at;
  for (auto&& [k, node] : t) {
    const std::string key(k.str());
    const std::string path = where + "." + key;
    const SourceLoc vloc = Loc(file, node.source());
    at[key] = vloc;
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      Fail(Loc(file, k.source()), path, "unknown key" + Suggest(key, keys));
    if (key == "min" || key == "max") {
      double x = 0;
      if (auto d = node.as_floating_point())
        x = d->get();
      else if (auto i = node.as_integer())
        x = static_cast<double>(i->get());
      else
        Fail(vloc, path, "expected a number, found " + Found(node));
      if (!std::isfinite(x)) Fail(vloc, path, "expected a finite number, found " + Found(node));
      (key == "min" ? c.min : c.max) = x;
      continue;
    }
    auto str = node.as_string();
    if (!str) Fail(vloc, path, "expected a string, found " + Found(node));
    const std::string v = str->get();
    if (key == "name") {
      c.name = v;
      const bool ok = std::all_of(c.name.begin(), c.name.end(), [](unsigned char ch) {
        return (ch >= 'a' && ch <= 'z') || std::isdigit(ch) || ch == '_' || ch == '-';
      });
      if (!ok || c.name.size() > 100)
        Fail(vloc, where + ".name",
             "expected a name of lowercase letters, digits, '_' and '-', found string \"" + c.name + "\"");
    } else if (key == "source")
      c.source = v;
    else if (key == "statement")
      c.statement = v;
    else if (key == "query")
      c.query = v;
    else if (key == "query_b")
      c.query_b = v;
    else if (key == "relation")
      c.relation = v;
    if (v.find_first_not_of(" \t\r\n") == std::string::npos)
      Fail(vloc, path, "expected a non-empty string, found \"\"");
  }
  for (const char* key : {"name", "source", "statement", "query"})
    if (!at.count(key)) Fail(c.loc, where + "." + key, "required key is missing");
  const auto& relations = ClaimRelations();
  std::string list;
  for (const auto& r : relations) list += (list.empty() ? "" : ", ") + r;
  if (!at.count("relation")) Fail(c.loc, where + ".relation", "required key is missing (one of " + list + ")");
  if (std::find(relations.begin(), relations.end(), c.relation) == relations.end())
    Fail(at["relation"], where + ".relation",
         "expected one of " + list + ", found string \"" + c.relation + "\"" + Suggest(c.relation, relations));
  const bool range = c.relation == "range", compare = c.relation == "greater" || c.relation == "less";
  if (range && !c.min && !c.max) Fail(c.loc, where + ".min", "required key is missing for a range (min, max or both)");
  if (!range && (c.min || c.max))
    Fail(at[c.min ? "min" : "max"], where + (c.min ? ".min" : ".max"), "only range claims have min and max");
  if (c.min && c.max && *c.min > *c.max)
    Fail(at["max"], where + ".max",
         "expected a value >= min = " + ValueText(Value{*c.min}) + ", found " + ValueText(Value{*c.max}));
  if (compare && c.query_b.empty())
    Fail(c.loc, where + ".query_b", "required key is missing for " + c.relation + " (the query of side B)");
  if (!compare && at.count("query_b"))
    Fail(at["query_b"], where + ".query_b", "only greater and less claims have query_b");
  return c;
}

void ParseClaims(const toml::node& node, const SourceLoc& loc, const std::string& file, std::vector<ClaimSpec>& out) {
  auto arr = node.as_array();
  if (!arr || !arr->is_array_of_tables() || arr->empty())
    Fail(loc, "claim", "expected an array of tables ([[claim]]), found " + Found(node));
  std::map<std::string, SourceLoc> names;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto& t = *arr->get(i)->as_table();
    ClaimSpec c = ParseClaim(t, file, i);
    auto [it, fresh] = names.emplace(c.name, Loc(file, t.get("name")->source()));
    if (!fresh)
      Fail(Loc(file, t.get("name")->source()), "claim[" + std::to_string(i) + "].name",
           "expected a name unique in the study, found string \"" + c.name + "\" again (first at line " +
               std::to_string(it->second.line) + ", column " + std::to_string(it->second.column) + ")");
    out.push_back(std::move(c));
  }
}

/// The [[table]] tables (docs/reproduction.md): name, title, query, note.
void ParseTables(const toml::node& node, const SourceLoc& loc, const std::string& file, std::vector<TableSpec>& out) {
  auto arr = node.as_array();
  if (!arr || !arr->is_array_of_tables() || arr->empty())
    Fail(loc, "table", "expected an array of tables ([[table]]), found " + Found(node));
  const auto schema = GetSchema();
  std::vector<std::string> keys;
  for (const auto& k : schema->table) keys.push_back(k.key);
  std::map<std::string, SourceLoc> names;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto& t = *arr->get(i)->as_table();
    TableSpec ts;
    ts.loc = Loc(file, t.source());
    const std::string where = "table[" + std::to_string(i) + "]";
    std::map<std::string, SourceLoc> at;
    for (auto&& [k, node2] : t) {
      const std::string key(k.str());
      const std::string path = where + "." + key;
      const SourceLoc vloc = Loc(file, node2.source());
      at[key] = vloc;
      if (std::find(keys.begin(), keys.end(), key) == keys.end())
        Fail(Loc(file, k.source()), path, "unknown key" + Suggest(key, keys));
      auto str = node2.as_string();
      if (!str) Fail(vloc, path, "expected a string, found " + Found(node2));
      const std::string v = str->get();
      if (v.find_first_not_of(" \t\r\n") == std::string::npos)
        Fail(vloc, path, "expected a non-empty string, found \"\"");
      if (key == "name") {
        const bool ok = std::all_of(v.begin(), v.end(), [](unsigned char ch) {
          return (ch >= 'a' && ch <= 'z') || std::isdigit(ch) || ch == '_' || ch == '-';
        });
        if (!ok || v.size() > 100)
          Fail(vloc, path, "expected a name of lowercase letters, digits, '_' and '-', found string \"" + v + "\"");
        ts.name = v;
      } else if (key == "title") {
        ts.title = v;
      } else if (key == "query") {
        ts.query = v;
      } else if (key == "note") {
        ts.note = v;
      }
    }
    for (const char* key : {"name", "title", "query"})
      if (!at.count(key)) Fail(ts.loc, where + "." + key, "required key is missing");
    auto [it, fresh] = names.emplace(ts.name, at["name"]);
    if (!fresh)
      Fail(at["name"], where + ".name",
           "expected a name unique in the study, found string \"" + ts.name + "\" again (first at line " +
               std::to_string(it->second.line) + ", column " + std::to_string(it->second.column) + ")");
    out.push_back(std::move(ts));
  }
}

/// Best-effort key path of a line that failed to parse: the last [table] header above it and the
/// bare key at the start of the line ("study.seed"), or "" when neither can be told.
std::string SyntaxErrorKeyPath(const std::string& text, int line) {
  std::istringstream in(text);
  std::string l, table;
  for (int i = 1; std::getline(in, l); ++i) {
    const auto first = l.find_first_not_of(" \t");
    const std::string t = first == std::string::npos ? "" : l.substr(first);
    if (i < line) {
      if (t.rfind("[", 0) == 0) {  // [table] or [[array.of.tables]]
        const std::size_t open = t.rfind("[[", 0) == 0 ? 2 : 1;
        const auto close = t.find(']', open);
        if (close != std::string::npos) table = t.substr(open, close - open);
      }
      continue;
    }
    std::size_t n = 0;
    while (n < t.size() && (std::isalnum(static_cast<unsigned char>(t[n])) || t[n] == '_' || t[n] == '-')) ++n;
    const std::string key = t.rfind("[", 0) == 0 ? "" : t.substr(0, n);
    if (table.empty()) return key;
    return key.empty() ? table : table + "." + key;
  }
  return table;
}

std::uint64_t Hash64(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, then a splitmix finaliser
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  std::uint64_t st = h;
  return SplitMix64(st);
}

/// The study settings that enter a trial key, and the model version (docs/storage.md "Trial keys").
std::string StudyCanon(const Spec& spec, const Schema& schema, int key_version) {
  const StudySettings& st = spec.study;
  if (key_version == 1)
    return "study.seed=" + std::to_string(st.seed) + "\nstudy.duration=" + ValueText(Value{st.duration}) +
           "\nstudy.warmup=" + ValueText(Value{st.warmup}) + "\nstudy.record_every=" + std::to_string(st.record_every) +
           "\nstudy.snapshot_every=" + std::to_string(st.snapshot_every) + "\nversion=" + homeo::ModelVersion() + "\n";
  const std::pair<const char*, Value> settings[] = {{"study.duration", Value{st.duration}},
                                                    {"study.record_every", Value{st.record_every}},
                                                    {"study.seed", Value{st.seed}},
                                                    {"study.snapshot_every", Value{st.snapshot_every}},
                                                    {"study.warmup", Value{st.warmup}}};
  std::string canon = "keys=2\n";
  for (const auto& [path, value] : settings) {
    const auto def = std::find_if(schema.study.begin(), schema.study.end(),
                                  [&, p = path](const FieldDef& f) { return f.path == p; });
    if (def == schema.study.end()) throw std::logic_error(std::string("no schema field ") + path);
    const std::string text = ValueText(value);
    if (text != ValueText(def->KeyDefault())) canon += std::string(path) + "=" + text + "\n";
  }
  return canon + "version=" + homeo::ModelVersion() + "\n";
}

/// The parameters of one point that enter a trial key: version 1 every one, version 2 those not at
/// their default (a section's kind at the section's default kind, a field at its kind's default,
/// or at the default it had when keys were made where that has changed: FieldDef::key_default).
std::string ParamsCanon(const Schema& schema, const ParamSet& params, int key_version) {
  std::string canon;
  for (const auto& [path, value] : params) {
    const std::string text = ValueText(value);
    if (key_version >= 2) {
      const std::string sec = path.substr(0, path.find('.'));
      const SectionDef* sd = schema.Section(sec);
      if (!sd) throw std::logic_error("no schema section for " + path);
      if (path == sec + ".kind") {
        if (text == ValueText(Value{sd->default_kind})) continue;
      } else {
        const auto kind = params.find(sec + ".kind");
        const FieldDef* f = kind == params.end() ? nullptr : schema.Field(path, std::get<std::string>(kind->second));
        if (!f) throw std::logic_error("no schema field for " + path);
        if (text == ValueText(f->KeyDefault())) continue;
      }
    }
    canon += path + "=" + text + "\n";
  }
  return canon;
}
}  // namespace

std::string Suggest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    const std::size_t d = Levenshtein(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  const std::size_t dot = word.rfind('.');
  const std::size_t last = dot == std::string::npos ? word.size() : word.size() - dot - 1;
  if (best.empty() || best_d > std::max<std::size_t>(2, last / 3)) return "";
  return " (did you mean \"" + best + "\"?)";
}

std::string ParamsJson(const ParamSet& p) {
  std::string out = "{";
  bool first = true;
  for (const auto& [k, v] : p) {
    out += (first ? "" : ", ") + ValueText(Value{k}) + ": " + ValueText(v);
    first = false;
  }
  return out + "}";
}

std::string HashHex(const std::string& s) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(Hash64(s)));
  return buf;
}

Spec ParseSpecText(const std::string& text, const std::string& file) {
  Spec spec;
  spec.file = file;
  spec.text = text;
  spec.hash = HashHex(text);
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    const SourceLoc loc{file, static_cast<int>(e.source().begin.line), static_cast<int>(e.source().begin.column)};
    const std::string path = SyntaxErrorKeyPath(text, loc.line);
    throw SpecError(loc.Str() + ": " + (path.empty() ? "" : path + ": ") +
                    "TOML syntax error: " + std::string(e.description()));
  }
  bool has_name = false, has_study = false;
  for (auto&& [k, node] : root) {
    const std::string key(k.str());
    const SourceLoc loc = Loc(file, k.source());
    if (key == "study") {
      auto t = node.as_table();
      if (!t) Fail(loc, "study", "expected a table, found " + Found(node));
      has_study = true;
      ParseStudy(*t, file, spec.study, has_name);
    } else if (IsParamSection(key)) {
      auto t = node.as_table();
      if (!t) Fail(loc, key, "expected a table, found " + Found(node));
      std::vector<Assignment> as;
      Flatten(*t, key + ".", file, as);
      for (const auto& a : as) CheckPathExists(a.path, a.loc);
      spec.base.insert(spec.base.end(), as.begin(), as.end());
    } else if (key == "sweep") {
      spec.sweep_loc = loc;
      auto t = node.as_table();
      if (!t) Fail(loc, "sweep", "expected a table, found " + Found(node));
      for (auto&& [sk, sn] : *t) {
        const std::string skey(sk.str());
        const SourceLoc sloc = Loc(file, sk.source());
        if (skey == "grid")
          spec.grid = ParseAxes(sn, "sweep.grid", file);
        else if (skey == "zip") {
          spec.zip = ParseAxes(sn, "sweep.zip", file);
          CheckZip(spec.zip, "sweep.zip");
        } else if (skey == "variants") {
          auto arr = sn.as_array();
          if (arr && arr->empty()) Fail(sloc, "sweep.variants", "expected at least one variant, found an empty list");
          if (!arr || !arr->is_array_of_tables())
            Fail(sloc, "sweep.variants", "expected an array of tables ([[sweep.variants]]), found " + Found(sn));
          for (std::size_t i = 0; i < arr->size(); ++i)
            spec.variants.push_back(ParseVariant(*arr->get(i)->as_table(), file, i));
        } else {
          Fail(sloc, "sweep." + skey, "unknown key" + Suggest(skey, {"grid", "zip", "variants"}));
        }
      }
    } else if (key == "report") {
      auto t = node.as_table();
      if (!t) Fail(loc, "report", "expected a table, found " + Found(node));
      ParseReport(*t, file, spec.report);
    } else if (key == "claim") {
      ParseClaims(node, loc, file, spec.claims);
    } else if (key == "table") {
      ParseTables(node, loc, file, spec.tables);
    } else {
      Fail(loc, key,
           "unknown section" +
               Suggest(key, {"study", "robot", "controller", "model", "task", "sweep", "report", "claim", "table"}));
    }
  }
  if (!has_name)
    Fail({file, 1, 1}, "study.name",
         has_study ? "required key is missing" : "required section [study] with a name is missing");
  CheckNoRepeat({&spec.grid, &spec.zip});
  for (const auto& v : spec.variants) CheckNoRepeat({&spec.grid, &spec.zip, &v.grid, &v.zip});
  return spec;
}

Spec ParseSpecFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw SpecError(path + ":1:1: cannot read the spec file (Is a directory)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SpecError(path + ":1:1: cannot read the spec file (" + std::string(std::strerror(errno)) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseSpecText(ss.str(), path);
}

std::string CanonicalPoint(const Spec& spec, const ParamSet& params) {
  const auto schema = GetSchema();
  return StudyCanon(spec, *schema, kKeyVersion) + ParamsCanon(*schema, params, kKeyVersion);
}

std::vector<Trial> Expand(const Spec& spec, std::int64_t max_trials, int key_version) {
  if (key_version < 1 || key_version > kKeyVersion)
    throw std::invalid_argument("trial keys of version " + std::to_string(key_version) +
                                " are not known to this homeo");
  const auto schema_ref = GetSchema();
  const Schema& schema = *schema_ref;
  std::vector<Variant> variants = spec.variants;
  if (variants.empty()) variants.push_back(Variant{"", {}, {}, {}, {}});

  // Count first so a huge grid is refused before anything is built (saturating: no overflow).
  auto sat_mul = [](std::int64_t a, std::int64_t b) {
    std::int64_t r;
    return __builtin_mul_overflow(a, b, &r) ? INT64_MAX : r;
  };
  auto sat_add = [](std::int64_t a, std::int64_t b) {
    std::int64_t r;
    return __builtin_add_overflow(a, b, &r) ? INT64_MAX : r;
  };
  std::int64_t points = 0;
  for (const auto& v : variants) {
    std::int64_t n = 1;
    for (const auto* axes : {&spec.grid, &v.grid})
      for (const auto& ax : *axes) n = sat_mul(n, static_cast<std::int64_t>(ax.values.size()));
    if (!spec.zip.empty()) n = sat_mul(n, static_cast<std::int64_t>(spec.zip.front().values.size()));
    if (!v.zip.empty()) n = sat_mul(n, static_cast<std::int64_t>(v.zip.front().values.size()));
    points = sat_add(points, n);
  }
  const std::int64_t total = sat_mul(points, spec.study.repetitions);
  if (total > max_trials)
    Fail(spec.sweep_loc.line > 0 ? spec.sweep_loc : SourceLoc{spec.file, 1, 1}, "sweep",
         "expected at most " + std::to_string(max_trials) + " trials (raise it with --max-trials), found " +
             (total == INT64_MAX ? std::string("more than 9.2e18") : std::to_string(total)));

  // Paths that vary across the study, for display.
  std::set<std::string> swept_set;
  for (const auto* axes : {&spec.grid, &spec.zip})
    for (const auto& ax : *axes) swept_set.insert(ax.path);
  for (const auto& v : variants) {
    for (const auto* axes : {&v.grid, &v.zip})
      for (const auto& ax : *axes) swept_set.insert(ax.path);
    if (spec.variants.size() > 1)
      for (const auto& a : v.set) swept_set.insert(a.path);
  }
  const std::vector<std::string> swept(swept_set.begin(), swept_set.end());

  const std::string study_canon = StudyCanon(spec, schema, key_version);

  std::vector<Trial> trials;
  std::set<std::string> seen_points;
  int point_index = 0;
  for (const auto& v : variants) {
    std::vector<const SweepAxis*> grid;
    for (const auto& ax : spec.grid) grid.push_back(&ax);
    for (const auto& ax : v.grid) grid.push_back(&ax);
    const std::size_t zip_top = spec.zip.empty() ? 1 : spec.zip.front().values.size();
    const std::size_t zip_var = v.zip.empty() ? 1 : v.zip.front().values.size();
    std::vector<std::size_t> idx(grid.size(), 0);
    for (;;) {
      for (std::size_t zt = 0; zt < zip_top; ++zt) {
        for (std::size_t zv = 0; zv < zip_var; ++zv) {
          // Merge: base < variant.set < sweep values (later wins).
          std::map<std::string, const Assignment*> merged;
          for (const auto& a : spec.base) merged[a.path] = &a;
          for (const auto& a : v.set) merged[a.path] = &a;
          for (std::size_t g = 0; g < grid.size(); ++g) merged[grid[g]->path] = &grid[g]->values[idx[g]];
          for (const auto& ax : spec.zip) merged[ax.path] = &ax.values[zt];
          for (const auto& ax : v.zip) merged[ax.path] = &ax.values[zv];

          ParamSet params;
          std::map<std::string, std::string> kinds;
          for (const auto& sec : schema.sections) {
            if (!sec.active_section.empty()) {
              const std::string& on = kinds[sec.active_section];
              if (std::find(sec.active_kinds.begin(), sec.active_kinds.end(), on) == sec.active_kinds.end()) {
                kinds[sec.name] = "";  // inactive: no parameters, and none may be given
                continue;
              }
            }
            std::string kind = sec.default_kind;
            auto it = merged.find(sec.name + ".kind");
            if (it != merged.end()) {
              const Assignment& a = *it->second;
              auto s = std::get_if<std::string>(&a.value);
              if (!s) Fail(a.value_loc, a.path, "expected a string, found " + ValueFound(a.value));
              if (std::find(sec.kinds.begin(), sec.kinds.end(), *s) == sec.kinds.end()) {
                std::string list;
                for (const auto& k : sec.kinds) list += (list.empty() ? "" : ", ") + std::string("\"") + k + "\"";
                Fail(a.value_loc, a.path,
                     "expected one of " + list + ", found string \"" + *s + "\"" + Suggest(*s, sec.kinds));
              }
              kind = *s;
            }
            kinds[sec.name] = kind;
            params[sec.name + ".kind"] = Value{kind};
            for (const auto& f : sec.fields)
              if (f.kind == kind) params[f.path] = f.default_value;
          }
          // Every assignment written for this point must apply to its kinds, with the right type.
          auto check = [&](const Assignment& a) {
            const std::string sec = a.path.substr(0, a.path.find('.'));
            if (kinds.count(sec) && kinds[sec].empty()) {
              const SectionDef* sd = schema.Section(sec);
              Fail(a.loc, a.path,
                   "expected no " + sec + ".* keys with " + sd->active_section + ".kind = \"" +
                       kinds[sd->active_section] + "\", found one");
            }
            if (a.path == sec + ".kind") return;
            const FieldDef* f = schema.Field(a.path, kinds[sec]);
            if (!f) {
              const SectionDef* sd = schema.Section(sec);
              for (const auto& other : sd->fields)
                if (other.path == a.path)
                  Fail(a.loc, a.path,
                       "expected a key of " + sec + ".kind = \"" + kinds[sec] + "\", found a key of " + sec +
                           ".kind = \"" + other.kind + "\"");
              Fail(a.loc, a.path, "unknown parameter" + Suggest(a.path, AllPaths()));
            }
            CheckValue(*f, a.value, a.value_loc);
          };
          for (const auto& a : spec.base) check(a);
          for (const auto& a : v.set) check(a);
          for (const auto& [path, a] : merged) {
            check(*a);
            const std::string sec = path.substr(0, path.find('.'));
            if (path == sec + ".kind") continue;
            params[path] = CheckValue(*schema.Field(path, kinds[sec]), a->value, a->value_loc);
          }
          const std::string canon = ParamsCanon(schema, params, key_version);
          if (seen_points.insert(canon).second) {
            // The typed configuration of this point, bound once for all its repetitions.
            TrialConfig config;
            config.robot_kind = FindRobotKind(kinds["robot"]);
            const auto controller = FindControllerKind(kinds["controller"]);
            const auto model = controller && controller->has_model ? FindModelKind(kinds["model"]) : nullptr;
            if (!config.robot_kind || !controller || (controller->has_model && !model))
              throw std::logic_error("a kind was unregistered while a spec using it was expanded");
            // A kind's own checks across its fields (v1 > v0, an RL step that fits the control
            // period) throw while it binds: a spec error at the key they name (KeyError, or a
            // message that starts with the key), else at the section's kind.
            // A spec error at the key `path` where the spec gives it, else (a default value) at its
            // section's kind.
            const auto fail_at = [&](const std::string& path, const std::string& msg) {
              auto it = merged.find(path);
              if (it == merged.end()) it = merged.find(path.substr(0, path.find('.')) + ".kind");
              Fail(it != merged.end() ? it->second->value_loc : SourceLoc{spec.file, 1, 1}, path, msg);
            };
            const auto blame = [&](const std::string& section, const std::invalid_argument& e) {
              const auto* ke = dynamic_cast<const KeyError*>(&e);
              const std::string msg = e.what();
              std::string path = ke ? ke->path() : msg.substr(0, msg.find(' '));
              if (path.rfind(section + ".", 0) != 0) path = section + ".kind";
              const bool named = msg.rfind(path + " ", 0) == 0;  // "task.rl_step must be …": say it once
              fail_at(path, named ? msg.substr(path.size() + 1) : msg);
            };
            const auto bind = [&](const std::string& section, const auto& kind) {
              try {
                return kind->bind(params);
              } catch (const std::invalid_argument& e) {
                blame(section, e);  // throws the spec error
                throw;
              }
            };
            config.robot = bind("robot", config.robot_kind);
            config.controller = bind("controller", controller);
            if (model) config.model = bind("model", model);
            if (controller->episodic) {
              const auto task = FindTaskKind(kinds["task"]);
              if (!task) throw std::logic_error("a kind was unregistered while a spec using it was expanded");
              if (std::find(task->robots.begin(), task->robots.end(), kinds["robot"]) == task->robots.end()) {
                std::string ok;
                for (const auto& r : task->robots) ok += (ok.empty() ? "\"" : ", \"") + r + "\"";
                const auto it = merged.find("task.kind");
                Fail(it != merged.end() ? it->second->value_loc : SourceLoc{spec.file, 1, 1}, "task.kind",
                     "expected robot.kind " + ok + " for task.kind = \"" + kinds["task"] + "\", found robot.kind = \"" +
                         kinds["robot"] + "\"");
              }
              config.task = bind("task", task);
              auto misfit = config.controller->CheckRules(config.task->Rules());
              if (!misfit)
                misfit = CheckLearningBody(*config.robot, *config.controller, config.model.get(), *config.task);
              if (misfit) fail_at(misfit->path, misfit->message);
            }
            for (std::int64_t r = 0; r < spec.study.repetitions; ++r) {
              Trial t;
              t.key = HashHex(study_canon + canon + "repetition=" + std::to_string(r) + "\n");
              t.seed = MixSeed(static_cast<std::uint64_t>(spec.study.seed), Hash64(t.key)) & 0x7FFFFFFFFFFFFFFFULL;
              t.point = point_index;
              t.repetition = static_cast<int>(r);
              t.params = params;
              t.swept = swept;
              t.config = config;
              trials.push_back(std::move(t));
            }
            ++point_index;
          }
        }
      }
      // Odometer over the grid axes, last axis fastest.
      std::size_t g = grid.size();
      while (g > 0) {
        --g;
        if (++idx[g] < grid[g]->values.size()) break;
        idx[g] = 0;
        if (g == 0) {
          g = SIZE_MAX;
          break;
        }
      }
      if (grid.empty() || g == SIZE_MAX) break;
    }
  }
  return trials;
}

std::vector<std::string> SweptPaths(const Spec& spec) {
  std::set<std::string> out;
  for (const auto& t : Expand(spec, std::numeric_limits<std::int64_t>::max()))
    out.insert(t.swept.begin(), t.swept.end());
  return {out.begin(), out.end()};
}

}  // namespace homeo::engine
