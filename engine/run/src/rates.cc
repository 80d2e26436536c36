// Step rates and cost estimates (docs/performance.md "Cost estimates").

#include "homeo/run/rates.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "homeo/core/build_info.h"
#include "homeo/core/number_text.h"
#include "homeo/robots/physics.h"
#include "homeo/run/filesystem.h"

namespace homeo::engine {
namespace {

// How much slower than the linear model a trial runs with another model (nominal; used where a
// calibration lacks the exact combination).
double ModelSlowdown(const std::string& model) {
  static const std::map<std::string, double> slow = {{"lwr", 6.0}, {"rtrl", 2.6}, {"esn", 1.4}, {"rls", 1.0}};
  const auto it = slow.find(model);
  return it == slow.end() ? 1.0 : it->second;
}

std::string ParamString(const Trial& trial, const char* key, const std::string& fallback) {
  if (auto it = trial.params.find(key); it != trial.params.end())
    if (auto s = std::get_if<std::string>(&it->second)) return *s;
  return fallback;
}

}  // namespace

const RateTable& NominalRates() {
  // `homeo bench --calibrate` on the reference machine kind (2 cores), homeo-model-5; a learning
  // run's rate is that of its robot's control loop. Only ratios matter for shard balancing.
  static const RateTable t = [] {
    RateTable r;
    r.source = "nominal";
    r.parallel_efficiency = 0.9;
    r.rates = {
        {"toy1d/homeokinetic/linear", 3.0e6},   {"pendulum/homeokinetic/linear", 6.0e5},
        {"rover/homeokinetic/linear", 7.5e4},   {"sphere/homeokinetic/linear", 1.9e5},
        {"hexapod/homeokinetic/linear", 2.8e3}, {"wentelteefje/homeokinetic/linear", 8.0e3},
    };
    return r;
  }();
  return t;
}

double RateTable::Rate(const std::string& robot, const std::string& controller, const std::string& model) const {
  const std::string key = robot + "/" + controller + "/" + model;
  if (auto it = rates.find(key); it != rates.end() && it->second > 0) return it->second;
  // the robot's homeokinetic rate with the linear model, here or nominal, slowed by the model kind
  const std::string base = robot + "/homeokinetic/linear";
  double r = 0;
  if (auto it = rates.find(base); it != rates.end()) r = it->second;
  const RateTable& nominal = NominalRates();
  if (!(r > 0)) {
    if (this != &nominal) {
      if (auto it = nominal.rates.find(key); it != nominal.rates.end()) return it->second;
    }
    auto it = nominal.rates.find(base);
    r = it == nominal.rates.end() ? 1.0e5 : it->second;
  }
  return r / ModelSlowdown(model);
}

std::filesystem::path DefaultRatesPath() {
  if (const char* p = std::getenv("HOMEO_RATES"); p != nullptr && *p != '\0') return p;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x != nullptr && *x != '\0')
    return std::filesystem::path(x) / "homeo" / "rates.toml";
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0')
    return std::filesystem::path(h) / ".config" / "homeo" / "rates.toml";
  return "homeo-rates.toml";
}

std::string ReadRatesFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw BadInput("rates file " + path.string() + " does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) throw BadInput("rates file " + path.string() + " is not a file");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) throw BadInput("rates file " + path.string() + " cannot be read");
  return text.str();
}

RateTable LoadRates(const std::filesystem::path& path) { return ParseRates(ReadRatesFile(path), path.string()); }

RateTable ParseRates(const std::string& text, const std::string& source) {
  toml::table t;
  try {
    t = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw BadInput("rates file " + source + ": " + std::string(e.description()));
  }
  RateTable r;
  r.source = source;
  const auto* cal = t["calibration"].as_table();
  if (cal == nullptr) throw BadInput("rates file " + source + " has no [calibration] table");
  r.measured = (*cal)["measured"].value_or(std::string());
  r.host = (*cal)["host"].value_or(std::string());
  r.homeo = (*cal)["homeo"].value_or(std::string());
  r.model_version = (*cal)["model_version"].value_or(std::string());
  r.cores = static_cast<int>((*cal)["cores"].value_or(std::int64_t{0}));
  r.parallel_efficiency = (*cal)["parallel_efficiency"].value_or(0.9);
  if (!(r.parallel_efficiency > 0 && r.parallel_efficiency <= 1.5))
    throw BadInput("rates file " + source + ": parallel_efficiency must be in (0, 1.5]");
  const auto* rates = t["rates"].as_table();
  if (rates == nullptr) throw BadInput("rates file " + source + " has no [rates] table");
  for (const auto& [k, v] : *rates) {
    const auto d = v.value<double>();
    if (!d || !(*d > 0) || !std::isfinite(*d))
      throw BadInput("rates file " + source + ": rate \"" + std::string(k.str()) +
                     "\" must be a positive number of steps per second");
    r.rates[std::string(k.str())] = *d;
  }
  return r;
}

RateTable LocalRates() {
  const std::filesystem::path p = DefaultRatesPath();
  std::error_code ec;
  if (!std::filesystem::exists(p, ec)) return NominalRates();
  RateTable r = LoadRates(p);
  if (r.model_version != ModelVersion()) return NominalRates();  // measured on other code: stale
  return r;
}

SplitRates LoadSplitRates(const std::filesystem::path& path) {
  SplitRates s;
  s.text = ReadRatesFile(path);
  s.table = ParseRates(s.text, path.string());
  const RateTable& r = s.table;
  if (r.model_version != ModelVersion())
    throw BadInput("rates file " + path.string() + " was measured at model version " +
                   (r.model_version.empty() ? std::string("(none)") : r.model_version) + ", this homeo is " +
                   ModelVersion() +
                   ": its rates describe other code; measure them again with `homeo bench --calibrate`");
  if (r.rates.empty()) throw BadInput("rates file " + path.string() + " has no rates");
  s.fingerprint = RatesFingerprint(r);
  return s;
}

std::string SplitRatesText(const SplitRates& s) {
  if (s.Nominal()) return "the nominal rates";
  const RateTable& t = s.table;
  return "the rates measured " + (t.measured.empty() ? std::string("(when unknown)") : t.measured) +
         (t.host.empty() ? std::string() : " on " + t.host) + " (" + t.source + ", fingerprint " + s.fingerprint + ")";
}

std::string RatesFingerprint(const RateTable& t) {
  if (t.rates == NominalRates().rates) return "nominal";
  std::string canon;
  for (const auto& [k, v] : t.rates) canon += k + "=" + ShortestText(v) + "\n";
  return HashHex(canon);
}

void SaveRates(const RateTable& t, const std::filesystem::path& path) {
  std::ostringstream o;
  o << "# homeo bench --calibrate: control steps per second of one trial on one thread, recording as a\n"
       "# study does (docs/performance.md \"Cost estimates\"). Rerun it after changing machine or homeo.\n"
       "[calibration]\n";
  o << "measured = \"" << t.measured << "\"\nhost = \"" << t.host << "\"\nhomeo = \"" << t.homeo
    << "\"\nmodel_version = \"" << t.model_version << "\"\ncores = " << t.cores
    << "\nparallel_efficiency = " << t.parallel_efficiency << "\n\n[rates]\n";
  o.precision(6);
  for (const auto& [k, v] : t.rates) o << "\"" << k << "\" = " << std::fixed << v << "\n";
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  WriteFileAtomic(path, o.str());
}

namespace {

// The trial's robot, controller and model kinds ("-": a controller without a model).
struct TrialKinds {
  std::string robot, controller, model;
};
TrialKinds KindsOf(const Trial& trial) {
  return {trial.config.robot_kind ? trial.config.robot_kind->name : "?",
          ParamString(trial, "controller.kind", "homeokinetic"),
          trial.config.model ? ParamString(trial, "model.kind", "linear") : "-"};
}

}  // namespace

std::string RateKey(const Trial& trial) {
  const TrialKinds k = KindsOf(trial);
  return k.robot + "/" + k.controller + "/" + k.model;
}

double TrialSteps(const Trial& trial, const StudySettings& study) {
  if (trial.config.task) {
    const EpisodeRules r = trial.config.task->Rules();
    return static_cast<double>(r.episodes) * static_cast<double>(r.steps) * r.control_steps;
  }
  return study.duration / robots::kControlPeriod;
}

double EstimatedSeconds(const Trial& trial, const StudySettings& study, const RateTable& rates) {
  const TrialKinds k = KindsOf(trial);
  return TrialSteps(trial, study) / rates.Rate(k.robot, k.controller, k.model);
}

CostEstimate EstimateCost(const std::vector<Trial>& trials, const StudySettings& study, const RateTable& rates,
                          int threads) {
  CostEstimate c;
  c.threads = std::max(threads, 1);
  for (const Trial& t : trials) {
    const double s = EstimatedSeconds(t, study, rates);
    c.core_seconds += s;
    c.longest = std::max(c.longest, s);
  }
  const double eff = c.threads > 1 ? rates.parallel_efficiency : 1.0;
  c.wall_seconds = std::max(c.longest, c.core_seconds / (c.threads * eff));
  return c;
}

}  // namespace homeo::engine
