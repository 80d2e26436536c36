#include "homeo/report/report.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include "homeo/analysis/metrics.h"
#include "homeo/analysis/pareto.h"
#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/core/build_info.h"
#include "homeo/kinds/registry.h"
#include "homeo/report/document.h"
#include "homeo/report/gnuplot.h"
#include "homeo/report/pareto.h"
#include "homeo/report/table_format.h"
#include "homeo/robots/physics.h"
#include "homeo/run/run_dir.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

using Table = data::ResultsDb::Table;

/// A figure of the report: one or more SVG panels drawn from one data file and script.
struct Figure {
  std::string title, caption;
  std::vector<std::string> panels;  ///< SVG file names (relative to the plots directory)
  std::vector<std::string> panel_titles;
  std::string data, script;  ///< file names in the plots directory
  std::string error;         ///< why it could not be drawn (then no panels)
  bool declared = false;     ///< from the spec (its failure is the user's input)
  bool no_data = false;      ///< the error is only that there is nothing to draw yet
  DocTable table;            ///< an optional table under the figure
};

std::string Num(double v) { return JsonNumber(v); }

/// A plot with nothing to draw yet (no done trial, no value): a note, not the spec's fault.
class NoData : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string Slug(const std::string& s) {
  std::string o;
  for (unsigned char c : s) o += std::isalnum(c) ? static_cast<char>(std::tolower(c)) : '-';
  std::string r;
  for (char c : o)
    if (!(c == '-' && (r.empty() || r.back() == '-'))) r += c;
  while (!r.empty() && r.back() == '-') r.pop_back();
  return r.substr(0, 40);
}

/// The done trials a plot reads: the results view plus the trial's point index and trajectory.
Table ReadTrials(data::ResultsDb& db, const std::string& where) {
  std::string sql =
      "SELECT (SELECT point FROM trials WHERE trials.key = results.key) AS \"__point\", "
      "(SELECT trajectory FROM trials WHERE trials.key = results.key) AS \"__trajectory\", * "
      "FROM results WHERE status = 'done'";
  if (!where.empty()) {
    CheckSqlCondition(where);
    sql += " AND (" + where + ")";
  }
  return db.Query(sql);
}

int Col(const Table& t, const std::string& name) {
  for (std::size_t i = 0; i < t.columns.size(); ++i)
    if (t.columns[i] == name) return static_cast<int>(i);
  return -1;
}

std::optional<double> NumberAt(const Table& t, std::size_t r, int c) {
  if (c < 0) return std::nullopt;
  const data::CellKind k = t.kinds[r][static_cast<std::size_t>(c)];
  if (k != data::CellKind::kInteger && k != data::CellKind::kReal) return std::nullopt;
  return std::stod(*t.rows[r][static_cast<std::size_t>(c)]);
}

std::string TextAt(const Table& t, std::size_t r, int c) {
  if (c < 0) return "";
  const auto& v = t.rows[r][static_cast<std::size_t>(c)];
  return v ? *v : "NULL";
}

/// "model.kind = esn, robot.kind = rover" for row r (empty without group columns).
std::string GroupOf(const Table& t, std::size_t r, const std::vector<std::string>& group) {
  std::vector<std::string> parts;
  for (const auto& g : group) parts.push_back(g + " = " + TextAt(t, r, Col(t, g)));
  return Join(parts, ", ");
}

/// Groups in order of first appearance.
struct Groups {
  std::vector<std::string> labels;
  std::map<std::string, std::size_t> index;
  std::size_t Of(const std::string& label) {
    auto [it, added] = index.try_emplace(label, labels.size());
    if (added) labels.push_back(label);
    return it->second;
  }
};

double Aggregate(std::vector<double> v, const std::string& how) {
  if (how == "median") {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }
  return analysis::Summarise(v).mean;
}

/// An axis of parameter values: numeric if every value is, else categorical positions 0, 1, ...
struct Axis {
  bool numeric = true;
  std::vector<std::string> labels;  ///< categorical: value texts in order of appearance
  std::map<std::string, double> position;
};

Axis MakeAxis(const Table& t, int c, bool sort_numeric = false) {
  Axis a;
  std::vector<std::pair<double, std::string>> seen;
  std::set<std::string> have;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    if (t.kinds[r][static_cast<std::size_t>(c)] == data::CellKind::kNull) continue;  // rows without an x are not drawn
    const std::string s = TextAt(t, r, c);
    if (!have.insert(s).second) continue;
    const auto v = NumberAt(t, r, c);
    if (!v) a.numeric = false;
    seen.push_back({v.value_or(0), s});
  }
  if (sort_numeric && a.numeric) std::sort(seen.begin(), seen.end());
  for (std::size_t i = 0; i < seen.size(); ++i) {
    a.labels.push_back(seen[i].second);
    a.position[seen[i].second] = a.numeric ? seen[i].first : static_cast<double>(i);
  }
  return a;
}

std::string Tics(const Axis& a, const char* axis) {
  if (a.numeric) return "";
  std::string s = std::string("set ") + axis + "tics (";
  for (std::size_t i = 0; i < a.labels.size(); ++i)
    s += (i ? ", " : "") + GnuplotQuote(a.labels[i]) + " " + std::to_string(i);
  return s + ")\n";
}

class Drawer {
 public:
  /// `trials`: the run's plan by key (for the parameters behind a path plot's coverage cells).
  Drawer(data::ResultsDb& db, fs::path plots, std::string run_dir, const Spec& spec,
         const std::map<std::string, Trial>& trials)
      : db_(db), plots_(std::move(plots)), run_dir_(std::move(run_dir)), spec_(spec), trials_(trials) {}

  /// The done trials under `where`, read once per distinct condition.
  const Table& Trials(const std::string& where) {
    auto it = tables_.find(where);
    if (it == tables_.end()) it = tables_.emplace(where, ReadTrials(db_, where)).first;
    return it->second;
  }

  Figure Draw(const PlotSpec& p, int number) {
    Figure f;
    f.declared = false;
    f.title = p.title.empty() ? DefaultTitle(p) : p.title;
    base_ = (number < 10 ? "0" : "") + std::to_string(number) + "-" + p.kind + "-" +
            Slug(p.y[0] + (p.z.empty() ? "" : "-" + p.z));
    f.data = base_ + ".dat";
    f.script = base_ + ".gp";
    try {
      if (p.kind == "line" || p.kind == "scatter")
        Line(p, f);
      else if (p.kind == "pareto")
        Pareto(p, f);
      else if (p.kind == "heatmap")
        Heatmap(p, f);
      else
        Path(p, f);
    } catch (const NoData& e) {
      f.error = e.what();
      f.no_data = true;
      f.panels.clear();
    } catch (const std::exception& e) {
      f.error = e.what();
      f.panels.clear();
    }
    return f;
  }

  /// Learning curves of the run's learning runs (docs/rl.md): t_up and the return per episode,
  /// mean and 95 % CI over the runs of each parameter point (labelled by `varying`). Null when
  /// the run has no episodes.
  std::optional<Figure> LearningCurves(int number, const std::vector<std::string>& varying) {
    const Table& t = Trials("");
    const auto rows = db_.Query("SELECT key, episode, t_up, return, episode_steps FROM episodes ORDER BY key, episode");
    if (rows.rows.empty()) return std::nullopt;
    Figure f;
    f.title = "Learning curves: t_up and return per episode, reward over simulated time";
    base_ = (number < 10 ? "0" : "") + std::to_string(number) + "-learning";
    f.data = base_ + ".dat";
    f.script = base_ + ".gp";
    // key → its point's label; point label → episode → (t_up values, return values)
    std::map<std::string, std::string> label_of;
    std::map<std::string, double> dt_of;  // key → its RL step (s)
    const int kc = Col(t, "key"), dc = Col(t, "task.rl_step");
    std::vector<std::string> order;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      std::string label;
      for (const auto& v : varying)
        label += (label.empty() ? "" : ", ") + v + " = " + (Col(t, v) >= 0 ? TextAt(t, r, Col(t, v)) : "");
      if (label.empty()) label = "all runs";
      label_of[TextAt(t, r, kc)] = label;
      if (dc >= 0)
        if (const auto dt = NumberAt(t, r, dc)) dt_of[TextAt(t, r, kc)] = *dt;
      if (std::find(order.begin(), order.end(), label) == order.end()) order.push_back(label);
    }
    // Per episode: t_up, return, and (with the RL step known) the mean reward return/(steps·Δt) and
    // the run's simulated minutes at the episode's end.
    struct Values {
      std::vector<double> t_up, ret, reward, minutes;
    };
    std::map<std::string, std::map<long, Values>> curves;
    std::map<std::string, std::set<std::string>> runs;
    std::string key_of_time;
    double minutes = 0;
    for (const auto& row : rows.rows) {
      const auto it = label_of.find(row[0].value_or(""));
      if (it == label_of.end() || !row[1] || !row[2] || !row[3]) continue;
      auto& e = curves[it->second][std::stol(*row[1])];
      e.t_up.push_back(std::stod(*row[2]));
      e.ret.push_back(std::stod(*row[3]));
      const auto dt = dt_of.find(it->first);
      if (dt != dt_of.end() && row[4] && std::stod(*row[4]) > 0) {
        if (key_of_time != it->first) key_of_time = it->first, minutes = 0;  // rows come ordered by key, episode
        const double steps = std::stod(*row[4]);
        minutes += steps * dt->second / 60.0;
        e.reward.push_back(std::stod(*row[3]) / (steps * dt->second));
        e.minutes.push_back(minutes);
      }
      runs[it->second].insert(it->first);
    }
    if (curves.empty()) return std::nullopt;
    std::ostringstream dat;
    dat << "# episode\tt_up\tt_up_ci95\treturn\treturn_ci95\truns\tminutes\treward\treward_ci95\n";
    std::string plot_t, plot_r, plot_m;
    std::size_t block = 0;
    for (const auto& label : order) {
      const auto c = curves.find(label);
      if (c == curves.end()) continue;
      dat << "# " << label << "\n";
      for (const auto& [ep, v] : c->second) {
        const auto a = analysis::Summarise(v.t_up), b = analysis::Summarise(v.ret);
        dat << ep << "\t" << Num(a.mean) << "\t" << Num(a.n > 1 ? a.ci95 : 0) << "\t" << Num(b.mean) << "\t"
            << Num(b.n > 1 ? b.ci95 : 0) << "\t" << a.n;
        if (!v.reward.empty()) {
          const auto m = analysis::Summarise(v.minutes), w = analysis::Summarise(v.reward);
          dat << "\t" << Num(m.mean) << "\t" << Num(w.mean) << "\t" << Num(w.n > 1 ? w.ci95 : 0);
        } else {
          dat << "\tNaN\tNaN\tNaN";
        }
        dat << "\n";
      }
      dat << "\n\n";
      const std::string title = label + " (" + std::to_string(runs[label].size()) + " runs)";
      const std::string idx = GnuplotQuote(f.data) + " index " + std::to_string(block);
      plot_t += (plot_t.empty() ? "plot " : ", \\\n     ") + idx +
                " using 1:($2-$3):($2+$3) with filledcurves fs transparent solid 0.2 noborder lc " +
                std::to_string(block + 1) + " notitle, " + idx + " using 1:2 with lines lw 1.5 lc " +
                std::to_string(block + 1) + " title " + GnuplotQuote(title);
      plot_r += (plot_r.empty() ? "plot " : ", \\\n     ") + idx +
                " using 1:($4-$5):($4+$5) with filledcurves fs transparent solid 0.2 noborder lc " +
                std::to_string(block + 1) + " notitle, " + idx + " using 1:4 with lines lw 1.5 lc " +
                std::to_string(block + 1) + " title " + GnuplotQuote(title);
      plot_m += (plot_m.empty() ? "plot " : ", \\\n     ") + idx +
                " using 7:($8-$9):($8+$9) with filledcurves fs transparent solid 0.2 noborder lc " +
                std::to_string(block + 1) + " notitle, " + idx + " using 7:8 with lines lw 1.5 lc " +
                std::to_string(block + 1) + " title " + GnuplotQuote(title);
      ++block;
    }
    Write(f.data, dat.str());
    std::string scripts;
    for (const auto& [suffix, what, plot] :
         {std::tuple<std::string, std::string, std::string>{"-t_up", "t_up (s)", plot_t},
          {"-return", "return", plot_r},
          {"-minutes", "mean reward", dt_of.empty() ? "" : plot_m}}) {
      if (plot.empty()) continue;
      const std::string svg = base_ + suffix + ".svg", gp = base_ + suffix + ".gp";
      const bool over_time = suffix == "-minutes";
      PlotSpec ps;
      ps.x = over_time ? "simulated minutes" : "episode";
      ps.y = {what};
      const std::string title = over_time ? "mean reward per episode over simulated time" : what + " per episode";
      Write(gp, Header(ps, svg, title) + plot + "\n");
      f.panels.push_back(svg);
      f.panel_titles.push_back(title);
      scripts += (scripts.empty() ? "" : " ") + gp;
    }
    f.script = scripts;
    f.caption =
        "mean over the learning runs of each parameter point, shaded: 95 % confidence interval of the mean; "
        "t_up is the time in the task's goal region (swing_up: within π/4 of upright), the return Σ r·Δt; the "
        "mean reward of an episode is its return over its duration, plotted at the run's simulated time at the "
        "episode's end (thesis Fig 5.2).";
    return f;
  }

  /// The learned value and policy over the task's 2-D state at the end of the first learning
  /// run of each parameter point (at most 6), from its trajectory's last map snapshot.
  std::optional<Figure> ValueMaps(int number, const std::vector<std::string>& varying) {
    const Table& t = Trials("");
    const int tc = Col(t, "__trajectory"), kc = Col(t, "key"), pc = Col(t, "__point");
    if (tc < 0 || Col(t, "episodes_to_criterion") < 0) return std::nullopt;
    Figure f;
    f.title = "Learned value V(θ, ω) and policy at the end of learning";
    base_ = (number < 10 ? "0" : "") + std::to_string(number) + "-value-policy";
    f.data = base_ + ".dat";
    std::set<std::string> seen;
    std::string scripts;
    for (std::size_t r = 0; r < t.rows.size() && seen.size() < 6; ++r) {
      if (t.kinds[r][static_cast<std::size_t>(tc)] == data::CellKind::kNull) continue;
      if (!seen.insert(TextAt(t, r, pc)).second) continue;
      const std::string file = (fs::path(run_dir_) / TextAt(t, r, tc)).string();
      std::vector<std::uint64_t> dv, dx, dy;
      std::vector<double> value, policy, ax, ay;
      try {
        value = data::ReadDataset(file, "rl/value_map", &dv);
        policy = data::ReadDataset(file, "rl/policy_map", nullptr);
        ax = data::ReadDataset(file, "rl/map_axis0", &dx);
        ay = data::ReadDataset(file, "rl/map_axis1", &dy);
      } catch (const std::exception&) {
        continue;  // no maps recorded (task.record_every = 0)
      }
      if (dv.size() != 3 || dv[0] == 0) continue;
      const std::size_t k = dv[0] - 1, rows = dv[1], cols = dv[2];
      std::string label;
      for (const auto& v : varying)
        label += (label.empty() ? "" : ", ") + v + " = " + (Col(t, v) >= 0 ? TextAt(t, r, Col(t, v)) : "");
      label = (label.empty() ? "" : label + ", ") + "trial " + TextAt(t, r, kc);
      for (const auto& [what, m] :
           {std::pair<std::string, const std::vector<double>*>{"value", &value}, {"policy", &policy}}) {
        const std::string stem = base_ + "-" + std::to_string(seen.size()) + "-" + what;
        std::ostringstream dat;
        dat << cols;
        for (std::size_t c = 0; c < cols; ++c) dat << " " << Num(ax[k * cols + c]);
        dat << "\n";
        for (std::size_t i = 0; i < rows; ++i) {
          dat << Num(ay[k * rows + i]);
          for (std::size_t c = 0; c < cols; ++c) dat << " " << Num((*m)[(k * rows + i) * cols + c]);
          dat << "\n";
        }
        Write(stem + ".dat", dat.str());
        PlotSpec ps;
        ps.x = "θ (rad)";
        ps.y = {"ω (rad/s)"};
        std::string script = Header(ps, stem + ".svg", what + ": " + label, 560, 440);
        script +=
            "unset grid\nset datafile separator whitespace\nset autoscale xfix\nset autoscale yfix\n"
            "set palette defined (0 '#2166ac', 0.5 '#f7f7f7', 1 "
            "'#b2182b')\n";
        if (what == "policy") script += "set cbrange [-1:1]\n";
        script += "plot " + GnuplotQuote(stem + ".dat") + " matrix nonuniform with image notitle\n";
        Write(stem + ".gp", script);
        f.panels.push_back(stem + ".svg");
        f.panel_titles.push_back(what + ": " + label);
        scripts += (scripts.empty() ? "" : " ") + stem + ".gp";
      }
    }
    if (f.panels.empty()) return std::nullopt;
    f.script = scripts;
    f.data.clear();
    f.caption =
        "value V (the critic's estimate of the discounted future reward) and the policy's mean command "
        "s(A(θ, ω)) in [−1, 1] (the torque over its limit), θ = 0 upright (thesis Fig 5.1, Doya 2000).";
    return f;
  }

  /// Sec 5.4's gait matrices (controller.kind = "gait_matrix", docs/gait-matrix.md): the designed,
  /// learned and reward-learned matrices of the first learning run that has them, as heat maps
  /// (rows motors, columns sensors, as the thesis's Fig 5.3), and its reward over time in 10-s
  /// means (Fig 5.4) with the episodes (the phases) marked, and the front-left leg's two hip angles
  /// over the last 5 s of each episode, against time and against each other (Figs 5.5, 5.6).
  std::optional<Figure> GaitMatrices(int number) {
    const Table& t = Trials("");
    const int tc = Col(t, "__trajectory"), kc = Col(t, "key");
    if (tc < 0 || Col(t, "controller.designed_episodes") < 0) return std::nullopt;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      if (t.kinds[r][static_cast<std::size_t>(tc)] == data::CellKind::kNull) continue;
      const std::string file = (fs::path(run_dir_) / TextAt(t, r, tc)).string();
      std::vector<std::uint64_t> dims;
      std::vector<double> tt, reward, episode, x;
      std::map<std::string, std::vector<double>> mats;
      try {
        for (const char* name : {"gait/designed", "gait/learned", "gait/reward_learned"}) {
          mats[name] = data::ReadDataset(file, name, &dims);
          if (dims.size() != 3 || dims[0] == 0) throw std::runtime_error("no snapshot");
        }
        tt = data::ReadDataset(file, "t", nullptr);
        x = data::ReadDataset(file, "x", nullptr);
        reward = data::ReadDataset(file, "rl/reward", nullptr);
        episode = data::ReadDataset(file, "episode", nullptr);
      } catch (const std::exception&) {
        continue;  // not recorded (task.record_every = 0)
      }
      const std::size_t k = dims[0] - 1, rows = dims[1], cols = dims[2];
      Figure f;
      f.title = "Gait matrices and reward over time (thesis Figs 5.3, 5.4)";
      base_ = (number < 10 ? "0" : "") + std::to_string(number) + "-gait";
      std::string scripts;
      const std::string trial = "trial " + TextAt(t, r, kc);
      for (const auto& [name, title] : {std::pair<std::string, std::string>{
                                            "gait/designed", "designed W_D (spectral radius 1; applied as g_D·W_D)"},
                                        {"gait/learned", "W_B: eq 5.19 from the designed loop"},
                                        {"gait/reward_learned", "W̄_C: eqs 5.20/5.21 during homeokinesis"}}) {
        const std::string stem = base_ + "-" + name.substr(5);
        const auto& m = mats[name];
        std::ostringstream dat;
        for (std::size_t i = 0; i < rows; ++i) {
          for (std::size_t c = 0; c < cols; ++c) dat << (c ? " " : "") << Num(m[(k * rows + i) * cols + c]);
          dat << "\n";
        }
        Write(stem + ".dat", dat.str());
        PlotSpec ps;
        ps.x = "sensor j";
        ps.y = {"motor i"};
        std::string script = Header(ps, stem + ".svg", title + ", " + trial, 520, 460);
        script += "unset grid\nset datafile separator whitespace\nset xrange [-0.5:" + Num(cols - 0.5) +
                  "]\nset yrange [" + Num(rows - 0.5) +
                  ":-0.5]\nset palette defined (0 '#2166ac', 0.5 '#f7f7f7', 1 '#b2182b')\n";
        double amax = 1e-12;
        for (std::size_t i = 0; i < rows * cols; ++i) amax = std::max(amax, std::abs(m[k * rows * cols + i]));
        script += "set cbrange [" + Num(-amax) + ":" + Num(amax) + "]\n";
        script += "plot " + GnuplotQuote(stem + ".dat") + " matrix with image pixels notitle\n";
        Write(stem + ".gp", script);
        f.panels.push_back(stem + ".svg");
        f.panel_titles.push_back(title);
        scripts += (scripts.empty() ? "" : " ") + stem + ".gp";
      }
      // The reward in 10-s means, one block per episode.
      {
        const std::string stem = base_ + "-reward";
        std::ostringstream dat;
        dat << "# minute\tmean reward over 10 s\tepisode\n";
        double sum = 0, start = tt.empty() ? 0 : tt[0];
        std::size_t count = 0;
        for (std::size_t i = 0; i < tt.size() && i < reward.size() && i < episode.size(); ++i) {
          sum += reward[i];
          ++count;
          const bool last = i + 1 == tt.size() || episode[i + 1] != episode[i];
          if (last || tt[i + 1] - start >= 10.0 - 1e-9) {  // the window holds [start, start + 10 s)
            dat << Num((start + tt[i]) / 120.0) << "\t" << Num(sum / static_cast<double>(count)) << "\t"
                << Num(episode[i]) << "\n";
            if (last) dat << "\n";
            sum = 0, count = 0, start = i + 1 < tt.size() ? tt[i + 1] : 0;
          }
        }
        Write(stem + ".dat", dat.str());
        PlotSpec ps;
        ps.x = "simulated time (min)";
        ps.y = {"reward (10-s mean)"};
        std::string script = Header(ps, stem + ".svg", "reward over time, " + trial);
        script += "set yrange [-1:1]\nplot " + GnuplotQuote(stem + ".dat") +
                  " using 1:2:3 with lines lw 1.5 lc variable notitle\n";
        Write(stem + ".gp", script);
        f.panels.push_back(stem + ".svg");
        f.panel_titles.push_back("reward over time (colour: episode)");
        scripts += " " + stem + ".gp";
      }
      // The front-left leg over the last 5 s of each episode (Figs 5.5, 5.6): its two hip angles
      // against time, and against each other (the leg's path in configuration space).
      if (x.size() >= 2 * tt.size() && !tt.empty()) {
        const std::size_t n = x.size() / tt.size();
        const std::string stem = base_ + "-leg";
        std::ostringstream dat;
        dat << "# t in the window (s)\tup/down\tfront/back\tepisode\n";
        std::size_t first = 0;
        for (std::size_t i = 0; i < tt.size() && i < episode.size(); ++i) {
          const bool last = i + 1 == tt.size() || episode[i + 1] != episode[i];
          if (!last) continue;
          std::size_t from = first;
          while (from < i && tt[i] - tt[from] > 5.0 + 1e-9) ++from;
          for (std::size_t k = from; k <= i; ++k)
            dat << Num(tt[k] - tt[from]) << "\t" << Num(x[k * n]) << "\t" << Num(x[k * n + 1]) << "\t"
                << Num(episode[k]) << "\n";
          dat << "\n\n";
          first = i + 1;
        }
        Write(stem + ".dat", dat.str());
        PlotSpec ps;
        ps.x = "front/back (angle over its limit)";
        ps.y = {"up/down (angle over its limit)"};
        std::string script = Header(ps, stem + "-path.svg", "front-left leg, last 5 s of each episode, " + trial);
        script += "plot " + GnuplotQuote(stem + ".dat") + " using 3:2:4 with lines lw 1.2 lc variable notitle\n";
        ps.x = "time in the window (s)";
        ps.y = {"angle over its limit"};
        script += Header(ps, stem + "-time.svg", "front-left leg against time, " + trial);
        script += "plot " + GnuplotQuote(stem + ".dat") +
                  " using 1:2:4 with lines lw 1.2 lc variable title 'up/down', " + GnuplotQuote(stem + ".dat") +
                  " using 1:3:4 with lines dt 2 lw 1.2 lc variable title 'front/back'\n";
        Write(stem + ".gp", script);
        f.panels.push_back(stem + "-path.svg");
        f.panel_titles.push_back("front-left leg in configuration space (colour: episode)");
        f.panels.push_back(stem + "-time.svg");
        f.panel_titles.push_back("front-left leg against time (solid up/down, dashed front/back)");
        scripts += " " + stem + ".gp";
      }
      f.script = scripts;
      f.caption =
          "rows are motors, columns sensors (W_ij: sensor j to motor i), legs FL, FR, ML, MR, RL, RR, each up/down "
          "then front/back; the last snapshot of each matrix. Reward: the signed forward speed over v_ref; the "
          "episodes are the phases designed, learned, explore, reward_learned (controller.*_episodes).";
      return f;
    }
    return std::nullopt;
  }

 private:
  static std::string DefaultTitle(const PlotSpec& p) {
    if (p.kind == "heatmap") return p.z + " over " + p.x + " and " + p.y[0];
    if (p.kind == "path") return Join(p.y, ", ") + " against " + p.x;
    if (p.kind == "pareto") return "Pareto fronts: " + p.y[0] + " against " + p.x;
    return p.y[0] + " against " + p.x;
  }

  std::string Header(const PlotSpec& p, const std::string& svg, const std::string& title, int w = 720, int h = 460) {
    std::string s = "set terminal svg size " + std::to_string(w) + "," + std::to_string(h) +
                    " dynamic noenhanced font 'sans,11' background rgb 'white'\n";
    s += "set output " + GnuplotQuote(svg) + "\nset datafile separator '\\t'\nset datafile missing 'NaN'\nset grid\n";
    s += "set key below\nset format x '%.3g'\nset format y '%.3g'\nset title " + GnuplotQuote(title) + "\n";
    s += "set xlabel " + GnuplotQuote(p.x) + "\nset ylabel " + GnuplotQuote(p.y.size() == 1 ? p.y[0] : "") + "\n";
    if (p.log_x) s += "set logscale x\n";
    if (p.log_y) s += "set logscale y\n";
    return s;
  }

  void Write(const std::string& name, const std::string& text) {
    std::ofstream out(plots_ / name, std::ios::binary);
    out << text;
    if (!out) throw data::StorageError("cannot write " + (plots_ / name).string());
  }

  static const Table& Need(const Table& t, const std::string& what) {
    if (t.rows.empty()) throw NoData("no done trials" + (what.empty() ? "" : " match " + what));
    return t;
  }

  void RequireColumn(const Table& t, const std::string& c) {
    if (Col(t, c) < 0) throw std::runtime_error("this run has no column \"" + c + "\"");
  }

  void Line(const PlotSpec& p, Figure& f) {
    const Table& t = Need(Trials(p.where), p.where);
    RequireColumn(t, p.x);
    RequireColumn(t, p.y[0]);
    for (const auto& g : p.group) RequireColumn(t, g);
    const int xc = Col(t, p.x), yc = Col(t, p.y[0]), pc = Col(t, "__point");
    const Axis ax = MakeAxis(t, xc, true);
    Groups groups;
    // group → x label → values (line: over repetitions and other parameters; scatter: per point)
    std::vector<std::map<std::string, std::vector<double>>> byx;
    std::vector<std::map<std::string, std::pair<std::vector<double>, std::vector<double>>>> bypoint;
    const bool scatter = p.kind == "scatter";
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto y = NumberAt(t, r, yc);
      const std::size_t g = groups.Of(GroupOf(t, r, p.group));
      if (byx.size() <= g) byx.resize(g + 1), bypoint.resize(g + 1);
      if (!y || t.kinds[r][static_cast<std::size_t>(xc)] == data::CellKind::kNull) continue;
      if (scatter) {
        const auto x = NumberAt(t, r, xc);
        if (!x) continue;
        const std::string key = p.aggregate == "none" ? std::to_string(r) : TextAt(t, r, pc);
        bypoint[g][key].first.push_back(*x);
        bypoint[g][key].second.push_back(*y);
      } else {
        byx[g][TextAt(t, r, xc)].push_back(*y);
      }
    }
    std::ostringstream dat;
    dat << "# " << p.x << "\t" << p.y[0] << (scatter ? "" : "\tci95\tn") << "\n";
    std::string plot;
    std::size_t blocks = 0, values = 0;
    for (std::size_t g = 0; g < groups.labels.size(); ++g) {
      std::vector<std::pair<double, std::string>> rows;
      if (scatter) {
        for (const auto& [key, xy] : bypoint[g])
          rows.push_back({Aggregate(xy.first, p.aggregate), Num(Aggregate(xy.second, p.aggregate))});
      } else {
        for (const auto& [label, ys] : byx[g]) {
          const double x = ax.position.at(label);
          if (p.aggregate == "none") {
            for (double y : ys) rows.push_back({x, Num(y) + "\t0\t1"});
          } else {
            const auto s = analysis::Summarise(ys);
            rows.push_back({x, Num(Aggregate(ys, p.aggregate)) + "\t" + Num(s.ci95) + "\t" + std::to_string(s.n)});
          }
        }
      }
      if (rows.empty()) continue;
      std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      dat << "# " << (groups.labels[g].empty() ? "all" : groups.labels[g]) << "\n";
      for (const auto& [x, rest] : rows) dat << Num(x) << "\t" << rest << "\n";
      dat << "\n\n";
      values += rows.size();
      const std::string title = groups.labels[g].empty() ? (scatter ? "trials" : p.aggregate) : groups.labels[g];
      const std::string style = scatter                 ? "using 1:2 with points pt 7 ps 0.7"
                                : p.aggregate == "none" ? "using 1:2 with points pt 7 ps 0.6"
                                                        : "using 1:2:3 with yerrorlines pt 7 ps 0.6";
      plot += (plot.empty() ? "plot " : ", \\\n     ") + GnuplotQuote(f.data) + " index " + std::to_string(blocks) +
              " " + style + " title " + GnuplotQuote(title);
      ++blocks;
    }
    if (!values) throw NoData("no done trial has a value of " + p.y[0] + (scatter ? " and " + p.x : ""));
    Write(f.data, dat.str());
    const std::string svg = base_ + ".svg";
    const bool categorical = !scatter && !ax.numeric;
    Write(
        f.script,
        Header(p, svg, f.title) +
            (categorical ? Tics(ax, "x") + "set xrange [-0.5:" + std::to_string(ax.labels.size() - 0.5) + "]\n" : "") +
            plot + "\n");
    f.panels.push_back(svg);
    f.caption =
        std::string(
            scatter ? (p.aggregate == "none" ? "one point per trial"
                                             : "one point per parameter point (" + p.aggregate + " of its repetitions)")
            : p.aggregate == "none"
                ? "every trial"
                : p.aggregate + " over the done trials at each x (error bars: 95 % confidence interval of the mean)") +
        "; " + std::to_string(t.rows.size()) + " done trials" + (p.where.empty() ? "" : " where " + p.where) + ".";
  }

  void Pareto(const PlotSpec& p, Figure& f) {
    ParetoRequest req;
    req.objectives = {{p.x, p.x_sense == "max" ? 1 : -1}, {p.y[0], p.y_sense == "max" ? 1 : -1}};
    req.by = p.group;
    req.where = p.where;
    const ParetoResult r = ComputePareto(db_, req);
    if (r.groups.empty()) throw NoData("no done trial has values of both " + p.x + " and " + p.y[0]);
    std::ostringstream dat;
    dat << "# " << p.x << "\t" << p.y[0] << "\trank\n";
    std::string plot;
    const std::string hdr_over = Join(r.request.over, ", ");
    f.table.header = {"group", hdr_over, p.x, p.y[0], "trials"};
    for (std::size_t g = 0; g < r.groups.size(); ++g) {
      const auto& grp = r.groups[g];
      std::vector<std::string> parts;
      for (std::size_t i = 0; i < r.request.by.size(); ++i)
        parts.push_back(r.request.by[i] + " = " + (grp.by[i].kind == data::CellKind::kNull ? "NULL" : grp.by[i].text));
      const std::string label = parts.empty() ? "all points" : Join(parts, ", ");
      dat << "# " << label << ": all points\n";
      std::vector<std::pair<double, double>> front;
      for (const auto& pt : grp.points) {
        dat << Num(pt.objective[0].mean) << "\t" << Num(pt.objective[1].mean) << "\t" << pt.rank << "\n";
        if (pt.rank != 1) continue;
        front.push_back({pt.objective[0].mean, pt.objective[1].mean});
        std::vector<std::string> over;
        for (std::size_t i = 0; i < r.request.over.size(); ++i)
          over.push_back(pt.over[i].kind == data::CellKind::kNull ? "-" : pt.over[i].text);
        const std::string xs = ShortNumber(pt.objective[0].mean, 4) + " ± " + ShortNumber(pt.objective[0].ci95, 4);
        const std::string ys = ShortNumber(pt.objective[1].mean, 4) + " ± " + ShortNumber(pt.objective[1].ci95, 4);
        f.table.rows.push_back({label, Join(over, ", "), xs, ys, std::to_string(pt.trials)});
      }
      std::sort(front.begin(), front.end());
      dat << "\n\n# " << label << ": front (rank 1), by " << p.x << "\n";
      for (const auto& [x, y] : front) dat << Num(x) << "\t" << Num(y) << "\t1\n";
      dat << "\n\n";
      const std::string lc = " lc " + std::to_string(g + 1);
      plot += (plot.empty() ? "plot " : ", \\\n     ") + GnuplotQuote(f.data) + " index " + std::to_string(2 * g) +
              " using 1:2 with points pt 6 ps 0.6" + lc + " notitle, \\\n     " + GnuplotQuote(f.data) + " index " +
              std::to_string(2 * g + 1) + " using 1:2 with linespoints pt 7 ps 0.8" + lc + " title " +
              GnuplotQuote(label + " (HV " + ShortNumber(grp.hypervolume, 4) + ")");
    }
    Write(f.data, dat.str());
    const std::string svg = base_ + ".svg";
    Write(f.script, Header(p, svg, f.title) + plot + "\n");
    f.panels.push_back(svg);
    std::string ref = p.x + " " + ShortNumber(r.request.reference[0], 4) + ", " + p.y[0] + " " +
                      ShortNumber(r.request.reference[1], 4);
    f.caption = "Each point: the mean of a parameter point's repetitions (over " +
                (hdr_over.empty() ? "nothing" : hdr_over) + "); lines join each group's non-dominated points (" +
                p.x_sense + " " + p.x + ", " + p.y_sense + " " + p.y[0] +
                "). HV: hypervolume against the reference point (" + ref + (r.derived_reference ? ", derived" : "") +
                "); " + std::to_string(r.trials) + " done trials" + (p.where.empty() ? "" : " where " + p.where) + ".";
  }

  void Heatmap(const PlotSpec& p, Figure& f) {
    const Table& t = Need(Trials(p.where), p.where);
    for (const auto& c : {p.x, p.y[0], p.z}) RequireColumn(t, c);
    for (const auto& g : p.group) RequireColumn(t, g);
    const int xc = Col(t, p.x), yc = Col(t, p.y[0]), zc = Col(t, p.z);
    // Per group: its trials with an x, a y and a z; each panel's axes hold that group's values only.
    Groups groups;
    std::vector<Table> sub;
    std::vector<std::map<std::pair<std::string, std::string>, std::vector<double>>> cells;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const std::size_t g = groups.Of(GroupOf(t, r, p.group));
      if (cells.size() <= g) cells.resize(g + 1), sub.resize(g + 1);
      const auto z = NumberAt(t, r, zc);
      if (!z || t.kinds[r][static_cast<std::size_t>(xc)] == data::CellKind::kNull ||
          t.kinds[r][static_cast<std::size_t>(yc)] == data::CellKind::kNull)
        continue;
      cells[g][{TextAt(t, r, xc), TextAt(t, r, yc)}].push_back(*z);
      sub[g].rows.push_back(t.rows[r]);
      sub[g].kinds.push_back(t.kinds[r]);
    }
    std::ostringstream dat;
    dat << "# column index of " << p.x << "\trow index of " << p.y[0] << "\t" << p.aggregate << " " << p.z << "\n";
    for (std::size_t g = 0; g < groups.labels.size(); ++g) {
      if (cells[g].empty()) continue;
      const Axis ax = MakeAxis(sub[g], xc, true), ay = MakeAxis(sub[g], yc, true);
      dat << "# " << (groups.labels[g].empty() ? "all" : groups.labels[g]) << "\n";
      for (std::size_t i = 0; i < ax.labels.size(); ++i) {
        for (std::size_t j = 0; j < ay.labels.size(); ++j) {
          auto it = cells[g].find({ax.labels[i], ay.labels[j]});
          dat << i << "\t" << j << "\t" << (it == cells[g].end() ? "NaN" : Num(Aggregate(it->second, p.aggregate)))
              << "\n";
        }
        dat << "\n";
      }
      dat << "\n";
      const std::string svg =
          base_ + (groups.labels.size() > 1 ? "-" + std::to_string(f.panels.size() + 1) : "") + ".svg";
      const std::string title = groups.labels[g].empty() ? f.title : groups.labels[g];
      PlotSpec q = p;
      q.log_x = q.log_y = false;  // positions, not values
      std::string s = Header(q, svg, title, 560, 440);
      Axis cx = ax, cy = ay;
      cx.numeric = cy.numeric = false;
      s += Tics(cx, "x") + Tics(cy, "y") + "set xrange [-0.5:" + std::to_string(ax.labels.size() - 0.5) +
           "]\nset yrange [-0.5:" + std::to_string(ay.labels.size() - 0.5) + "]\nunset grid\nset cblabel " +
           GnuplotQuote(p.z) + "\nset palette defined (0 '#fde725', 0.5 '#21918c', 1 '#440154')\nplot " +
           GnuplotQuote(f.data) + " index " + std::to_string(f.panels.size()) +
           " using 1:2:(0.5):(0.5):3 with boxxyerror fs solid 1.0 noborder lc palette notitle, '' index " +
           std::to_string(f.panels.size()) +
           " using 1:2:(sprintf('%.3g', $3)) with labels textcolor rgb 'white' notitle\n";
      const std::string script =
          base_ + (groups.labels.size() > 1 ? "-" + std::to_string(f.panels.size() + 1) : "") + ".gp";
      Write(script, s);
      scripts_.push_back(script);
      f.panels.push_back(svg);
      f.panel_titles.push_back(title);
    }
    if (f.panels.empty()) throw NoData("no done trial has a value of " + p.z);
    Write(f.data, dat.str());
    f.script = Join(scripts_, " ");
    scripts_.clear();
    f.caption = "Colour and label: the " + p.aggregate + " of " + p.z + " over the done trials in each cell" +
                (p.where.empty() ? "" : " where " + p.where) + ".";
  }

  struct Series {
    std::vector<double> t, v;
  };

  /// Reads "name[i]" / "name[i,j]" of a trajectory file, with its time base.
  Series ReadSeries(const std::string& file, const std::string& ref) {
    const auto open = ref.find('[');
    const std::string name = ref.substr(0, open);
    std::vector<std::size_t> idx;
    if (open != std::string::npos) {
      std::stringstream ss(ref.substr(open + 1, ref.size() - open - 2));
      std::string part;
      while (std::getline(ss, part, ',')) idx.push_back(std::stoul(part));
    }
    std::vector<std::uint64_t> dims;
    std::vector<double> raw;
    if (!fs::exists(file))
      throw NoData("it needs the trajectory " + fs::path(file).filename().string() +
                   ", which this directory does not have (an archived study keeps none: run its spec locally "
                   "and report that run)");
    try {
      raw = data::ReadDataset(file, name, &dims);
    } catch (const std::exception&) {
      throw std::runtime_error("the trajectory " + fs::path(file).filename().string() + " has no dataset \"" + name +
                               "\"");
    }
    Series s;
    const std::string time = dims.size() == 3 ? "snapshot_t" : "t";
    s.t = data::ReadDataset(file, time);
    const std::size_t rows = dims.empty() ? 0 : dims[0];
    std::size_t stride = 1, offset = 0;
    const std::size_t want = dims.size() == 3 ? 2 : dims.size() == 2 ? 1 : 0;
    if (want == 2 && idx.size() == 1 && dims[2] == 1) idx.push_back(0);  // a column vector: "h[i]"
    if (idx.size() > want || (idx.size() < want && !(want == 1 && dims[1] == 1)))
      throw std::runtime_error("\"" + ref + "\": dataset " + name + " has " + std::to_string(dims.size()) +
                               " dimensions; give " +
                               (want == 2   ? "[row,column]"
                                : want == 1 ? "[column]"
                                            : "no index"));
    if (dims.size() == 2) {
      stride = dims[1];
      offset = idx.empty() ? 0 : idx[0];
      if (offset >= dims[1])
        throw std::runtime_error("\"" + ref + "\": dataset " + name + " has " + std::to_string(dims[1]) + " columns");
    } else if (dims.size() == 3) {
      if (idx[0] >= dims[1] || idx[1] >= dims[2])
        throw std::runtime_error("\"" + ref + "\": dataset " + name + " is " + std::to_string(dims[1]) + " x " +
                                 std::to_string(dims[2]));
      stride = dims[1] * dims[2];
      offset = idx[0] * dims[2] + idx[1];
    }
    for (std::size_t r = 0; r < rows; ++r) s.v.push_back(raw[r * stride + offset]);
    s.t.resize(std::min(s.t.size(), s.v.size()));
    return s;
  }

  void Path(const PlotSpec& p, Figure& f) {
    std::string where = p.where;
    if (!p.trial.empty()) {
      std::string key = "key = '";
      for (char c : p.trial) key += c == '\'' ? std::string("''") : std::string(1, c);
      key += "'";
      where = where.empty() ? key : "(" + where + ") AND " + key;
    }
    const Table& t = Need(Trials(where), where);
    for (const auto& g : p.group) RequireColumn(t, g);
    Groups groups;
    std::vector<std::size_t> first;  // first trial row of each group
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const std::size_t g = groups.Of(GroupOf(t, r, p.group));
      if (g == first.size()) first.push_back(r);
    }
    const std::size_t all_groups = first.size();
    if (first.size() > 6) first.resize(6);  // panels, not a wall of them
    std::ostringstream dat;
    std::size_t block = 0;
    std::vector<std::string> scripts, keys;
    for (std::size_t gi = 0; gi < first.size(); ++gi) {
      const std::size_t r = first[gi];
      const std::string key = TextAt(t, r, Col(t, "key"));
      keys.push_back(key);
      const std::string file = (fs::path(run_dir_) / TextAt(t, r, Col(t, "__trajectory"))).string();
      std::string label = groups.labels[gi].empty() ? "trial " + key : groups.labels[gi] + " (trial " + key + ")";
      const std::string svg = base_ + (first.size() > 1 ? "-" + std::to_string(gi + 1) : "") + ".svg";
      const std::string script = base_ + (first.size() > 1 ? "-" + std::to_string(gi + 1) : "") + ".gp";
      std::string plot;
      std::string extra;
      if (p.cells) {
        const auto trial = FindTrial(key);
        const auto grid = trial ? trial->config.robot->Coverage() : std::nullopt;
        if (!trial)
          throw std::runtime_error("cells: trial " + key +
                                   " is not in the plan of the run's study.toml (made by another homeo version?)");
        if (!grid) throw std::runtime_error("cells: trial " + key + " is not a mobile robot in the arena");
        if (p.x == "t") throw std::runtime_error("cells: x and y must be the robot's position (e.g. pose[0], pose[1])");
        const Series xs = ReadSeries(file, p.x), ys = ReadSeries(file, p.y[0]);
        analysis::GridCoverage cov(-grid->half, grid->half, grid->cells, -grid->half, grid->half, grid->cells);
        for (std::size_t i = 0; i < xs.v.size() && i < ys.v.size() && i < xs.t.size(); ++i)
          if (xs.t[i] >= spec_.study.warmup - 1e-9) cov.Add(xs.v[i], ys.v[i]);
        const double w = 2 * grid->half / grid->cells;
        dat << "# " << label << ": visited coverage cells (centre x, centre y, half width)\n";
        for (int ix = 0; ix < grid->cells; ++ix)
          for (int iy = 0; iy < grid->cells; ++iy)
            if (cov.Counts()[static_cast<std::size_t>(ix * grid->cells + iy)] > 0)
              dat << Num(-grid->half + (ix + 0.5) * w) << "\t" << Num(-grid->half + (iy + 0.5) * w) << "\t"
                  << Num(w / 2) << "\n";
        dat << "0\t0\t0\n\n\n";  // keeps the block non-empty
        plot += GnuplotQuote(f.data) + " index " + std::to_string(block++) +
                " using 1:2:3:3 with boxxyerror fs solid 0.3 noborder lc rgb '#4682b4' title " +
                GnuplotQuote(std::to_string(cov.VisitedCells()) + " of " + std::to_string(cov.CellCount()) +
                             " cells visited after the warm-up");
        extra = "set size ratio -1\nset xrange [" + Num(-grid->half) + ":" + Num(grid->half) + "]\nset yrange [" +
                Num(-grid->half) + ":" + Num(grid->half) + "]\n";
      }
      for (const auto& yref : p.y) {
        const Series ys = ReadSeries(file, yref);
        Series xs;
        if (p.x == "t")
          xs.v = ys.t;
        else
          xs = ReadSeries(file, p.x);
        if (p.x != "t" && xs.v.size() != ys.v.size())
          throw std::runtime_error(p.x + " and " + yref + " have different numbers of rows (" +
                                   std::to_string(xs.v.size()) + ", " + std::to_string(ys.v.size()) + ")");
        const std::size_t n = std::min(xs.v.size(), ys.v.size());
        const std::size_t step = std::max<std::size_t>(1, (n + 19999) / 20000);
        dat << "# " << label << ": " << p.x << "\t" << yref
            << (step > 1 ? " (every " + std::to_string(step) + "th row)" : "") << "\n";
        for (std::size_t i = 0; i < n; i += step) {
          // A periodic x that wraps (θ from +π to −π) starts a new line segment: one blank line.
          if (p.x_period > 0 && i >= step && std::abs(xs.v[i] - xs.v[i - step]) > p.x_period / 2) dat << "\n";
          dat << Num(xs.v[i]) << "\t" << Num(ys.v[i]) << "\n";
        }
        dat << "\n\n";
        plot += std::string(plot.empty() ? "" : ", \\\n     ") + GnuplotQuote(f.data) + " index " +
                std::to_string(block++) + " using 1:2 with lines lw 1 title " + GnuplotQuote(yref);
      }
      PlotSpec q = p;
      if (p.y.size() > 1) q.y = {""};
      Write(script, Header(q, svg, label, 640, p.cells ? 600 : 420) + extra + "plot " + plot + "\n");
      scripts.push_back(script);
      f.panels.push_back(svg);
      f.panel_titles.push_back(label);
    }
    Write(f.data, dat.str());
    f.script = Join(scripts, " ");
    f.caption = "Trajector" + std::string(keys.size() > 1 ? "ies of trials " : "y of trial ") + Join(keys, ", ") +
                (p.group.empty() ? "" : " (the first done trial of each " + Join(p.group, ", ") + ")") +
                (all_groups > first.size()
                     ? "; the first " + std::to_string(first.size()) + " of " + std::to_string(all_groups) + " groups"
                     : "") +
                (p.cells ? "; shaded: the coverage cells its recorded positions visited after the warm-up" : "") + ".";
  }

  const Trial* FindTrial(const std::string& key) const {
    auto it = trials_.find(key);
    return it == trials_.end() ? nullptr : &it->second;
  }

  data::ResultsDb& db_;
  fs::path plots_;
  std::string run_dir_;
  const Spec& spec_;
  std::string base_;
  std::vector<std::string> scripts_;
  const std::map<std::string, Trial>& trials_;
  std::map<std::string, Table> tables_;
};

std::string NowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

bool Varies(const Table& t, int c) {
  std::set<std::string> v;
  for (std::size_t r = 0; r < t.rows.size() && v.size() < 2; ++r)
    if (t.kinds[r][static_cast<std::size_t>(c)] != data::CellKind::kNull)
      v.insert(*t.rows[r][static_cast<std::size_t>(c)]);
  return v.size() > 1;
}

}  // namespace

std::vector<PlotSpec> DefaultPlots(const std::vector<std::string>& varying, const std::vector<std::string>& robot_kinds,
                                   const std::vector<std::string>& metrics) {
  auto varies = [&](const std::string& p) { return std::find(varying.begin(), varying.end(), p) != varying.end(); };
  auto has = [&](const std::string& m) { return std::find(metrics.begin(), metrics.end(), m) != metrics.end(); };
  auto robot = [&](const std::string& k) {
    return std::find(robot_kinds.begin(), robot_kinds.end(), k) != robot_kinds.end();
  };
  std::vector<std::string> group;
  if (varies("robot.kind")) group.push_back("robot.kind");
  if (varies("model.kind")) group.push_back("model.kind");
  if (varies("controller.kind")) group.push_back("controller.kind");
  std::vector<PlotSpec> out;
  auto add = [&](PlotSpec p) {
    if (p.group.empty()) p.group = group;
    out.push_back(std::move(p));
  };
  // Learning-rate plots: the trials of controllers that learn a model.
  std::string learning;
  for (const auto& c : ControllerKinds())
    if (!c->has_model) learning += (learning.empty() ? "" : " AND ") + ("\"controller.kind\" IS NOT '" + c->name + "'");
  if (varies("robot.terrain.difficulty")) {
    for (const char* m : {"pred_error", "coverage", "path_length"})
      if (has(m)) {
        PlotSpec p;
        p.kind = "line", p.x = "robot.terrain.difficulty", p.y = {m};
        p.title = std::string(m) + " against terrain difficulty α (thesis Figs 4.4-4.6)";
        add(p);
      }
  }
  const bool rates = varies("controller.eps_c") || varies("model.eps_a");
  if (rates && has("pred_error")) {
    for (const char* m : {"coverage", "path_length"})
      if (has(m)) {
        PlotSpec p;
        p.kind = "pareto", p.x = "pred_error", p.y = {m}, p.where = learning;
        p.title = std::string("Pareto fronts of ") + m + " against prediction error (thesis Figs 4.7-4.8)";
        add(p);
      }
  }
  if (varies("controller.eps_c") && varies("model.eps_a")) {
    for (const char* m : {"coverage", "pred_error"})
      if (has(m)) {
        PlotSpec p;
        p.kind = "heatmap", p.x = "controller.eps_c", p.y = {"model.eps_a"}, p.z = m, p.where = learning;
        p.title = std::string(m) + " over the learning rates ε_C and ε_A (thesis Fig 4.9)";
        add(p);
      }
  } else {
    for (const char* rate : {"controller.eps_c", "model.eps_a"})
      if (varies(rate))
        for (const char* m : {"coverage", "pred_error"})
          if (has(m)) {
            PlotSpec p;
            p.kind = "line", p.x = rate, p.y = {m}, p.log_x = true, p.where = learning;
            p.title = std::string(m) + " against " + rate + " (thesis Fig 4.9)";
            add(p);
          }
  }
  if (varies("controller.tau")) {
    PlotSpec p;
    p.kind = "line", p.x = "controller.tau",
    p.y = {has("coverage")   ? "coverage"
           : metrics.empty() ? "pred_error"
                             : metrics[0]};
    p.log_x = true, p.where = "\"controller.kind\" = 'noise'";
    p.group = {};
    for (const auto& g : group)
      if (g == "robot.kind") p.group.push_back(g);
    if (p.group.empty()) p.group = {"robot.kind"};
    p.title = p.y[0] + " against the noise correlation time τ (thesis Fig 4.10)";
    out.push_back(p);
  }
  // Each robot kind's own trajectory plot (thesis Figs 3.2, 3.6, 4.3), from the table of kinds.
  for (const auto& kind : RobotKinds())
    if (kind->plot && robot(kind->name)) {
      const TrajectoryPlotDef& d = *kind->plot;
      PlotSpec p;
      p.kind = "path", p.x = d.x, p.y = d.y, p.cells = d.cells, p.x_period = d.x_period;
      p.where = "\"robot.kind\" = '" + kind->name + "'";
      for (const auto& g : d.group_if_swept)
        if (varies(g)) p.group.push_back(g);
      p.title = d.title;
      out.push_back(p);
    }
  return out;
}

ReportSummary WriteReport(const ReportOptions& opt, ReportObserver& observer) {
  RunDir run = RunDir::OpenReadOnly(opt.dir);
  const fs::path dir(opt.dir);
  const fs::path out = opt.out.empty() ? dir / "report" : fs::path(opt.out);
  Spec spec;
  try {
    spec = run.StoredSpec();
  } catch (const SpecError& e) {
    throw BadInput(std::string("the run's spec: ") + e.what());
  }
  ReportSummary summary;
  {
    auto& db = run.db();
    const auto counts = db.Counts();
    // The plan once: its swept paths, and each trial's parameters for path plots' cells.
    std::map<std::string, Trial> plan;
    std::set<std::string> swept;
    std::vector<Trial> expanded;
    try {
      expanded = Expand(spec, std::numeric_limits<std::int64_t>::max(), run.KeyVersion());
    } catch (const SpecError& e) {
      throw std::runtime_error(e.what());  // the stored spec no longer expands: not the user's input now
    }
    for (auto& t : expanded) {
      swept.insert(t.swept.begin(), t.swept.end());
      const std::string key = t.key;
      plan.emplace(key, std::move(t));
    }
    Drawer drawer(db, out / "plots", dir.string(), spec, plan);
    const Table& all = drawer.Trials("");
    // What the done trials vary, which robots they hold and which metrics have values.
    std::vector<std::string> params, varying, kinds, metrics;
    for (const auto& r : db.Query("SELECT DISTINCT path FROM parameters ORDER BY path").rows) params.push_back(*r[0]);
    // The paths the spec sweeps (as `homeo plan` shows them) that take two values among the done
    // trials: not paths that merely differ between robot kinds' defaults.
    for (const auto& p : params) {
      const int c = Col(all, p);
      if (c >= 0 && swept.count(p) && Varies(all, c)) varying.push_back(p);
    }
    if (const int c = Col(all, "robot.kind"); c >= 0)
      for (std::size_t r = 0; r < all.rows.size(); ++r)
        if (std::find(kinds.begin(), kinds.end(), TextAt(all, r, c)) == kinds.end()) kinds.push_back(TextAt(all, r, c));
    for (const auto& m : db.Query("SELECT name FROM metric_names ORDER BY rowid").rows) {
      const int c = Col(all, *m[0]);
      if (c < 0) continue;
      for (std::size_t r = 0; r < all.rows.size(); ++r)
        if (all.kinds[r][static_cast<std::size_t>(c)] != data::CellKind::kNull) {
          metrics.push_back(*m[0]);
          break;
        }
    }
    // A learning run records its own trajectory (docs/rl.md): no robot trajectory plot for a robot
    // kind whose every trial is one.
    std::vector<std::string> trajectory_kinds;
    for (const auto& k : kinds)
      if (std::any_of(plan.begin(), plan.end(),
                      [&](const auto& kv) { return kv.second.config.robot_kind->name == k && !kv.second.config.task; }))
        trajectory_kinds.push_back(k);
    const auto learning = std::find_if(plan.begin(), plan.end(), [](const auto& kv) { return kv.second.config.task; });
    std::vector<PlotSpec> plots = spec.report.plots;
    const std::size_t declared = plots.size();
    if (spec.report.defaults)
      for (auto& p : DefaultPlots(varying, trajectory_kinds, metrics)) plots.push_back(std::move(p));

    fs::create_directories(out / "plots");
    for (const auto& e : fs::directory_iterator(out / "plots")) fs::remove(e.path());  // no stale plots
    std::vector<Figure> figures;
    int bad = 0;
    std::string gnuplot_error;
    // Runs a figure's scripts (space-separated) with gnuplot; its error, or gnuplot's absence.
    auto render = [&](Figure& f) {
      if (f.error.empty() && gnuplot_error.empty()) {
        std::stringstream ss(f.script);
        std::string s;
        while (ss >> s && f.error.empty()) {
          const std::string e = RunGnuplot(opt.gnuplot, out / "plots", s);
          if (e.rfind("gnuplot not found", 0) == 0)
            gnuplot_error = e;
          else if (!e.empty())
            f.error = e;
        }
      }
      if (!gnuplot_error.empty() && f.error.empty()) f.error = "not drawn: " + gnuplot_error;
    };
    for (std::size_t i = 0; i < plots.size(); ++i) {
      observer.Plot(static_cast<int>(i + 1), static_cast<int>(plots.size()), plots[i]);
      Figure f = drawer.Draw(plots[i], static_cast<int>(i + 1));
      f.declared = i < declared;
      render(f);
      if (!f.error.empty()) {
        f.panels.clear();
        const bool fatal = f.declared && !f.no_data;
        observer.Problem(static_cast<int>(i + 1), f.title, f.error, fatal);
        if (fatal) ++bad;
      }
      figures.push_back(std::move(f));
    }

    // Learning runs: their curves, value/policy maps and gait matrices (docs/rl.md).
    for (int which = 0; which < 3; ++which) {
      const int number = static_cast<int>(figures.size() + 1);
      auto f = which == 0   ? drawer.LearningCurves(number, varying)
               : which == 1 ? drawer.ValueMaps(number, varying)
                            : drawer.GaitMatrices(number);
      if (!f) continue;
      render(*f);
      if (!f->error.empty()) {
        f->panels.clear();
        observer.Problem(number, f->title, f->error, false);
      }
      figures.push_back(std::move(*f));
    }

    // The parameter points: every varying parameter, then each metric's mean ± 95 % CI.
    std::map<std::string, std::size_t> point_index;
    std::vector<std::size_t> point_first;
    std::vector<std::vector<std::vector<double>>> point_values;
    std::vector<std::size_t> point_trials;
    const int pc = Col(all, "__point");
    for (std::size_t r = 0; r < all.rows.size(); ++r) {
      auto [it, added] = point_index.try_emplace(TextAt(all, r, pc), point_first.size());
      if (added) point_first.push_back(r), point_values.emplace_back(metrics.size()), point_trials.push_back(0);
      ++point_trials[it->second];
      for (std::size_t m = 0; m < metrics.size(); ++m)
        if (auto v = NumberAt(all, r, Col(all, metrics[m]))) point_values[it->second][m].push_back(*v);
    }
    std::vector<std::string> header = varying;
    header.push_back("trials");
    for (const auto& m : metrics) header.push_back(m);
    std::vector<std::vector<std::string>> rows;  // shown: mean ± CI as text
    Table csv;                                   // points.csv: numbers in full, NULL empty
    csv.columns = header;
    for (const auto& m : metrics) csv.columns.push_back(m + "_ci95");
    for (std::size_t i = 0; i < point_first.size(); ++i) {
      std::vector<std::string> row;
      std::vector<std::optional<std::string>> cells, cis;
      for (const auto& p : varying) {
        row.push_back(TextAt(all, point_first[i], Col(all, p)));
        cells.push_back(all.rows[point_first[i]][static_cast<std::size_t>(Col(all, p))]);
      }
      row.push_back(std::to_string(point_trials[i]));
      cells.push_back(row.back());
      for (std::size_t m = 0; m < metrics.size(); ++m) {
        const auto s = analysis::Summarise(point_values[i][m]);
        row.push_back(s.n ? ShortNumber(s.mean, 4) + (s.n > 1 ? " ± " + ShortNumber(s.ci95, 4) : "") : "-");
        cells.push_back(s.n ? std::optional<std::string>(Num(s.mean)) : std::nullopt);
        cis.push_back(s.n ? std::optional<std::string>(Num(s.ci95)) : std::nullopt);
      }
      cells.insert(cells.end(), cis.begin(), cis.end());
      csv.kinds.emplace_back(cells.size(), data::CellKind::kText);
      csv.rows.push_back(std::move(cells));
      rows.push_back(std::move(row));
    }
    {
      std::ofstream f(out / "points.csv", std::ios::binary);
      PrintTable(csv, "csv", f);
      if (!f) throw data::StorageError("cannot write " + (out / "points.csv").string());
    }
    const std::size_t shown = std::min<std::size_t>(rows.size(), 200);

    // Provenance.
    robots::InitPhysics();
    std::string spec_hash = spec.hash;
    for (const auto& r : db.Query("SELECT spec_hash FROM studies ORDER BY updated_at DESC LIMIT 1").rows)
      spec_hash = r[0].value_or(spec_hash);
    char host[256] = {0};
    gethostname(host, sizeof host - 1);
    const std::vector<std::pair<std::string, std::string>> prov = {
        {"spec hash", spec_hash},
        {"homeo",
         std::string(homeo::Version()) + " (commit " + homeo::GitCommit() + ", " + homeo::ModelVersion() + ")"},
        {"ODE", robots::PhysicsConfiguration()},
        {"HDF5", data::Hdf5Version()},
        {"SQLite", data::ResultsDb::Version()},
        {"gnuplot", GnuplotVersion(opt.gnuplot)},
        {"host", host},
        {"date", NowUtc()},
        {"run directory", fs::absolute(dir).lexically_normal().string()},
    };

    // The document, rendered twice.
    ReportDocument doc;
    doc.title = spec.study.name;
    doc.description = spec.study.description;
    doc.trials = counts.total(), doc.done = counts.done, doc.failed = counts.failed, doc.pending = counts.pending;
    doc.duration = spec.study.duration, doc.warmup = spec.study.warmup, doc.repetitions = spec.study.repetitions;
    if (learning != plan.end()) {
      const EpisodeRules r = learning->second.config.task->Rules();
      std::ostringstream note;
      note << "Each trial: a learning run of " << r.episodes << " episodes of up to " << r.steps * r.Dt()
           << " s (docs/rl.md); " << spec.study.repetitions << " repetitions per parameter point.";
      doc.trial_note = note.str();
    }
    if (!spec.claims.empty()) {  // the same table as `homeo check` (docs/claims.md)
      summary.claims = EvaluateClaims(run, spec.claims);
      doc.claims = ClaimTable(summary.claims);
      for (const auto& c : summary.claims) doc.claims_passed += c.status == ClaimStatus::kPass;
    }
    for (auto& f : figures) {
      DocFigure df;
      df.title = f.title, df.error = f.error, df.caption = f.caption, df.data = f.data, df.table = f.table;
      if (f.error.empty())
        for (std::size_t k = 0; k < f.panels.size(); ++k)
          df.panels.push_back({f.panels[k], k < f.panel_titles.size() ? f.panel_titles[k] : f.title});
      doc.figures.push_back(std::move(df));
    }
    doc.points.header = header;
    doc.points.rows = std::move(rows);
    doc.points_shown = shown;
    doc.spec_text = spec.text;
    doc.provenance = prov;

    for (const auto& [name, text] :
         {std::pair<std::string, std::string>{"report.md", RenderMarkdown(doc)}, {"index.html", RenderHtml(doc)}}) {
      const fs::path tmp = out / (name + ".tmp");
      std::ofstream f(tmp, std::ios::binary);
      f << text;
      f.close();
      if (!f) throw data::StorageError("cannot write " + tmp.string());
      fs::rename(tmp, out / name);
    }
    for (const auto& f : figures) summary.drawn += f.error.empty();
    summary.figures = figures.size();
    summary.bad = bad;
    summary.gnuplot_error = gnuplot_error;
    summary.index = out / "index.html";
    summary.markdown = out / "report.md";
    summary.document = std::move(doc);
  }
  return summary;
}

}  // namespace homeo::engine
