#include "homeo/spec/schema.h"

#include <cstdio>
#include <mutex>
#include <sstream>

#include "homeo/kinds/registry.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {
namespace {

Schema BuildSchema() {
  Schema s;
  auto study = [&](const char* name, FieldType t, Value def, double lo, double hi, bool range, const char* unit,
                   const char* doc) {
    s.study.push_back(
        {std::string("study.") + name, t, std::move(def), lo, hi, range, {}, "", unit, doc, std::nullopt});
  };
  const StudySettings d;
  study("name", FieldType::kString, Value{std::string()}, 0, 0, false, "",
        "study name (required); letters, digits, '_', '-', '.'; the default run directory is runs/<name>");
  study("description", FieldType::kString, Value{std::string()}, 0, 0, false, "", "free text");
  study("seed", FieldType::kInt, Value{d.seed}, 0, 9.2e18, true, "",
        "study seed; each trial's seed derives from (seed, trial key)");
  study("repetitions", FieldType::kInt, Value{d.repetitions}, 1, 100000, true, "",
        "trials per parameter point (repetition index is part of the trial key)");
  study("duration", FieldType::kReal, Value{d.duration}, 0.01, 1e7, true, "s",
        "simulated seconds per trial (one control step = 0.01 s); a learning run's length is its task's "
        "episodes instead");
  study("warmup", FieldType::kReal, Value{d.warmup}, 0, 1e7, true, "s",
        "simulated seconds excluded from metrics; must be < duration");
  study("record_every", FieldType::kInt, Value{d.record_every}, 1, 1e9, true, "steps",
        "control steps between recorded trajectory rows");
  study("snapshot_every", FieldType::kInt, Value{d.snapshot_every}, 1, 1e9, true, "steps",
        "control steps between snapshots of the controller and model parameters");

  // The kinded sections, from the table of kinds (their first kind is the default).
  SectionDef robot{"robot", {}, "", {}, "the world: robot and environment", "", {}};
  for (const auto& k : RobotKinds()) {
    robot.kinds.push_back(k->name);
    for (auto& f : k->fields()) robot.fields.push_back(std::move(f));
  }
  SectionDef controller{"controller", {}, "", {}, "the controller", "", {}};
  std::vector<std::string> with_model;
  for (const auto& k : ControllerKinds()) {
    controller.kinds.push_back(k->name);
    if (k->has_model) with_model.push_back(k->name);
    for (auto& f : k->fields()) controller.fields.push_back(std::move(f));
  }
  std::string which;
  for (std::size_t i = 0; i < with_model.size(); ++i)
    which += (i == 0 ? "" : i + 1 == with_model.size() ? " and " : ", ") + ("\"" + with_model[i] + "\"");
  SectionDef model{
      "model",      {},        "", {}, "the controller's internal forward model (controller.kind " + which + ")",
      "controller", with_model};
  for (const auto& k : ModelKinds()) {
    model.kinds.push_back(k->name);
    for (auto& f : k->fields()) model.fields.push_back(std::move(f));
  }
  std::vector<std::string> episodic;
  for (const auto& k : ControllerKinds())
    if (k->episodic) episodic.push_back(k->name);
  std::string which_episodic;
  for (std::size_t i = 0; i < episodic.size(); ++i)
    which_episodic += (i == 0 ? "" : i + 1 == episodic.size() ? " and " : ", ") + ("\"" + episodic[i] + "\"");
  SectionDef task{"task",
                  {},
                  "",
                  {},
                  "the learning task of a learning run: robot, reward and episodes (controller.kind " + which_episodic +
                      "; docs/rl.md)",
                  "controller",
                  episodic};
  for (const auto& k : TaskKinds()) {
    task.kinds.push_back(k->name);
    for (auto& f : k->fields()) task.fields.push_back(std::move(f));
  }
  for (auto* sec : {&robot, &controller, &model, &task})
    sec->default_kind = sec->kinds.empty() ? "" : sec->kinds.front();
  s.sections = {std::move(robot), std::move(controller), std::move(model), std::move(task)};

  // The keys of a [[claim]] (docs/claims.md).
  s.claim = {
      {"name", "string", "yes", "unique in the study; lowercase letters, digits, '_' and '-'"},
      {"source", "string", "yes", "where the thesis says it (\"Fig 4.5\", \"Sec 3.2\")"},
      {"statement", "string", "yes", "what the thesis says, in words"},
      {"query", "string", "yes",
       "one read-only SQL statement on the run's results: rows (group, value), or (value) for one group; "
       "NULL values are skipped and counted"},
      {"relation", "string", "yes", "`range`, `increasing`, `decreasing`, `greater` or `less` (see [Claims](#claims))"},
      {"min", "real", "range: min or max", "lowest allowed group mean"},
      {"max", "real", "range: min or max", "highest allowed group mean"},
      {"query_b", "string", "greater, less", "the other side B of the comparison, of the same shape as query"},
  };
  // The keys of a [[table]] (docs/reproduction.md).
  s.table = {
      {"name", "string", "yes", "unique in the study; lowercase letters, digits, '_' and '-'"},
      {"title", "string", "yes", "the table's heading on the reproduction page"},
      {"query", "string", "yes", "one read-only SQL statement on the run's results; its columns and rows as they come"},
      {"note", "string", "", "a line under the table"},
  };
  return s;
}

std::string TypeName(const FieldDef& f) {
  switch (f.type) {
    case FieldType::kBool:
      return "bool";
    case FieldType::kInt:
      return "integer";
    case FieldType::kReal:
      return "real";
    case FieldType::kString:
      return "string";
    case FieldType::kChoice:
      return "string";
  }
  return "?";
}

std::string RangeText(const FieldDef& f) {
  if (f.type == FieldType::kChoice) {
    std::string list;
    for (const auto& c : f.choices) list += (list.empty() ? "" : ", ") + ("`\"" + c + "\"`");
    return list;
  }
  if (!f.has_range) return "";
  auto num = [&](double v) {
    if (f.type == FieldType::kInt) return std::to_string(static_cast<long long>(v));
    return ValueText(Value{v});
  };
  return "[" + num(f.min) + ", " + num(f.max) + "]";
}

}  // namespace

const std::vector<std::string>& ClaimRelations() {
  static const std::vector<std::string> relations = {"range", "increasing", "decreasing", "greater", "less"};
  return relations;
}

const SectionDef* Schema::Section(const std::string& name) const {
  for (const auto& s : sections)
    if (s.name == name) return &s;
  return nullptr;
}

const FieldDef* Schema::Field(const std::string& path, const std::string& kind) const {
  const auto dot = path.find('.');
  const SectionDef* s = Section(path.substr(0, dot));
  if (!s) return nullptr;
  for (const auto& f : s->fields)
    if (f.path == path && (f.kind.empty() || f.kind == kind)) return &f;
  return nullptr;
}

std::shared_ptr<const Schema> GetSchema() {
  // Rebuilt when a kind is registered or unregistered (tests add kinds of their own).
  static std::mutex mu;
  static std::shared_ptr<const Schema> schema;
  static std::uint64_t generation = 0;
  std::lock_guard<std::mutex> g(mu);
  if (!schema || generation != RegistryGeneration()) {
    generation = RegistryGeneration();
    schema = std::make_shared<const Schema>(BuildSchema());
  }
  return schema;
}

std::string SpecReferenceMarkdown() {
  const auto schema = GetSchema();
  const Schema& s = *schema;
  std::ostringstream o;
  o << "# Study spec reference\n\n"
       "<!-- Generated by `homeo spec-doc` from the same field definitions the parser uses;\n"
       "     a test fails when this file and the parser disagree. Do not edit by hand. -->\n\n"
       "A study spec is a TOML file with the sections below. Every key is optional unless marked\n"
       "required; unknown keys are errors. Numbers must be finite; integers are accepted where a\n"
       "real is expected. Parameter paths (`robot.*`, `controller.*`, `model.*`) can be swept\n"
       "(see [Sweeps](#sweeps)); `study.*` cannot.\n\n";
  auto row = [&](const FieldDef& f) {
    o << "| `" << f.path << "` | " << TypeName(f) << " | ";
    const std::string dv = ValueText(f.default_value);
    o << (f.path == "study.name" ? "required" : (dv == "\"\"" ? "" : "`" + dv + "`")) << " | " << RangeText(f) << " | "
      << f.unit << " | " << f.doc << " |\n";
  };
  o << "## [study]\n\n| key | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& f : s.study) row(f);
  for (const auto& sec : s.sections) {
    o << "\n## [" << sec.name << "]\n\n" << sec.doc << ". `" << sec.name << ".kind` is one of ";
    for (std::size_t i = 0; i < sec.kinds.size(); ++i) o << (i ? ", " : "") << "`\"" << sec.kinds[i] << "\"`";
    o << " (default `\"" << sec.default_kind << "\"`); each kind has its own keys, and a key of\n"
      << "another kind is an error.\n";
    for (const auto& kind : sec.kinds) {
      o << "\n### " << sec.name << ".kind = \"" << kind << "\"\n\n"
        << "| key | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
      for (const auto& f : sec.fields)
        if (f.kind == kind) row(f);
    }
  }
  o << R"(
## Sweeps

```toml
[sweep.grid]                 # Cartesian product of every list
"controller.eps_c" = [0.01, 0.1]
"model.eps_a"      = [0.01, 0.1]

[sweep.zip]                  # lists of equal length that advance together
"robot.alpha" = [0.5, 1.0]
"robot.noise" = [0.01, 0.02]

[[sweep.variants]]           # sub-sweeps, each with its own fixed values, grid and zip
name = "toy"
set  = { "robot.kind" = "toy1d" }
grid = { "controller.eps_c" = [0.5, 1.0] }
```

| key | type | meaning |
|---|---|---|
| `sweep.grid` | table: path → non-empty list | Cartesian product over the listed values |
| `sweep.zip` | table: path → list, all of one length | the lists advance together |
| `sweep.variants` | array of tables | each variant: `name` (string), `set` (path → value), `grid`, `zip` |

The parameter points are: for each variant in order (or once, with no variants), the fixed
values of the base sections overridden by the variant's `set`, times the product of the
top-level and the variant's `grid` axes (in the order written, the last axis fastest), times
the rows of the `zip` lists. Each point is run `study.repetitions` times. Values in a list must
be distinct. Two points that resolve to the same parameters are run once.

A trial's **key** is a hash of what makes it different: the kinds and parameters that are not
at their defaults, the `study` settings seed, duration, warmup, record_every and
snapshot_every that are not at theirs, its repetition index and the model version; its
**seed** derives from the study seed and the key. A parameter added to a kind later, with a
default that keeps today's behaviour, so changes no key and no seed. Editing a study never
changes the numbers of a trial whose key stays.

## [report]

What `homeo report DIR` draws. Without `[[report.plot]]` it draws the defaults: for the
parameters the study sweeps, prediction error, coverage and path length against
`robot.terrain.difficulty` (thesis Figs 4.4-4.6); Pareto fronts of coverage and of path length
against prediction error when learning rates are swept (Figs 4.7-4.8); heatmaps over
`controller.eps_c` × `model.eps_a`, or lines against the one swept (Fig 4.9); coverage against
`controller.tau` for the noise controller (Fig 4.10); x, c and h over time of a toy1d trial
(Fig 3.2); the pendulum's visited (θ, ω) (Fig 3.6); the path of a mobile robot with its visited
coverage cells (Fig 4.3). Curves are split by `robot.kind`, `model.kind` and `controller.kind`
where they vary. Changing `[report]` does not change any trial's key.

```toml
[report]
defaults = true          # also draw the defaults (default: only when no plot is declared)

[[report.plot]]
kind = "pareto"          # line, scatter, pareto, heatmap or path
x = "pred_error"         # parameter path or metric (path plots: a trajectory series or "t")
y = "coverage"
group = ["model.kind"]   # one curve (heatmaps, path plots: one panel) per value
where = "\"robot.terrain.difficulty\" = 0.5"   # SQL condition on the results view
x_sense = "min"          # pareto: directions of the objectives
y_sense = "max"
title = "Fronts at α = 0.5"
```

| key | kinds | meaning |
|---|---|---|
| `kind` | all | `line` (aggregate of y per x value, 95 % CI bars), `scatter` (a point per parameter point, or per trial with `aggregate = "none"`), `pareto` (means per parameter point; the non-dominated ones joined; hypervolume in the legend), `heatmap` (aggregate of `z` per (x, y) cell), `path` (series of one trial's trajectory) |
| `x`, `y` | all | parameter paths or metrics; path plots: trajectory series `"dataset"`, `"dataset[column]"` or `"dataset[row,column]"` for snapshots (e.g. `"pose[0]"`, `"world/theta"`, `"controller/C[0,0]"`), x may be `"t"`, and y a list |
| `z` | heatmap | the metric coloured |
| `group` | all | parameter path or list of them |
| `aggregate` | line, scatter, heatmap | `mean` (default), `median`, `none` (every trial; not for heatmaps) |
| `where` | all | SQL condition on the `results` view (docs/schema.md) |
| `trial` | path | the key of the trial to draw (default: the first done trial of each group) |
| `cells` | path | shade the coverage cells visited after the warm-up (mobile robots) |
| `x_sense`, `y_sense` | pareto | `min` or `max` (default: minimise x, maximise y) |
| `log_x`, `log_y` | all | logarithmic axes |
| `title` | all | the figure's title (text, escaped in HTML) |
)";
  o << R"(
## Claims

What the thesis says about a study's figures, as tests on the run's results: `homeo check DIR`
evaluates every `[[claim]]` and prints PASS, FAIL or MISSING (too little data) for each, and
`homeo report` shows the same table. Claims do not change any trial's key or the plan. The
statistics are in [claims.md](claims.md).

```toml
[[claim]]
name = "coverage-falls-with-alpha"
source = "Fig 4.5"
statement = "coverage falls as the terrain gets harder"
query = "SELECT \"robot.terrain.difficulty\", coverage FROM results WHERE \"robot.kind\" = 'rover'"
relation = "decreasing"
```

| key | type | required | meaning |
|---|---|---|---|
)";
  for (const auto& k : s.claim)
    o << "| `" << k.key << "` | " << k.type << " | " << k.required << " | " << k.doc << " |\n";
  o << R"(
| relation | passes when |
|---|---|
| `range` | every group's mean lies in [`min`, `max`] (either bound may be omitted); each group needs 2 values |
| `increasing` | the 95 % interval of Spearman's ρ of value against group (Fisher z, se = 1.06/√(n − 3)) lies above 0; needs 4 rows and 2 groups, numeric groups |
| `decreasing` | that interval lies below 0 |
| `greater` | for every group, the 95 % Welch interval of mean(A) − mean(B) (A: `query`, B: `query_b`) lies above 0; each side needs 2 values per group, and both the same groups |
| `less` | that interval lies below 0 |

A claim with too few values is MISSING: neither passed nor failed, and `homeo check` exits 3 as
for a failed one. A failing `query` is reported with the claim (exit 2).

## [[table]]

A table of the study's results for its reproduction page: `homeo reproduction` runs each
`query` on the archived results and shows its columns and rows as they come (round in SQL:
`round(avg(coverage), 3)`). Tables are analysis, not parameters: they change no trial key.

```toml
[[table]]
name = "by-alpha"
title = "Coverage by terrain difficulty"
query = "SELECT \"robot.terrain.difficulty\" AS alpha, round(avg(coverage), 3) AS coverage, count(*) AS n FROM results GROUP BY 1"
```

| key | type | required | meaning |
|---|---|---|---|
)";
  for (const auto& k : s.table)
    o << "| `" << k.key << "` | " << k.type << " | " << (k.required.empty() ? "no" : k.required) << " | " << k.doc
      << " |\n";
  return o.str();
}

}  // namespace homeo::engine
