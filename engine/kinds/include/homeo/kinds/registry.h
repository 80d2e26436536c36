#pragma once
// The table of kinds: one entry per robot, controller and model kind. The spec schema (and so
// the parser, the defaults and docs/spec.md), the plan's typed trial configurations, the result
// columns, the report's default plots and the benchmark all iterate this table; nothing else
// in homeo names a kind. Adding a kind is one file (its parameter struct's visitor, its config
// class with the factory) plus one line in registry.cc's list (or a RegisterRobotKind call).

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/kinds/fields.h"
#include "homeo/learners/controller.h"
#include "homeo/learners/model.h"
#include "homeo/robots/world.h"

namespace homeo::engine {

/// The coverage grid of a mobile robot's arena: cells × cells over [−half, half]².
struct CoverageGrid {
  double half = 0;
  int cells = 0;
};

/// Where each column of a world's state vector is, by dataset and column name (the world's
/// StateGroups in order). Metrics look their inputs up here instead of using fixed offsets.
class StateLayout {
 public:
  explicit StateLayout(std::vector<robots::StateGroup> groups);
  /// Offset of `column` of `dataset` in the state vector; throws std::logic_error if absent.
  Eigen::Index Column(const std::string& dataset, const std::string& column) const;
  /// Offset of a one-column dataset (its only column).
  Eigen::Index Column(const std::string& dataset) const;
  const std::vector<robots::StateGroup>& groups() const { return groups_; }
  Eigen::Index size() const { return size_; }

 private:
  std::vector<robots::StateGroup> groups_;
  Eigen::Index size_ = 0;
};

/// Accumulates some of a trial's metrics over the steps after warm-up.
class MetricGroup {
 public:
  virtual ~MetricGroup() = default;
  /// One control step: sensors x and the world's state (laid out as the StateLayout says).
  virtual void Add(const Eigen::VectorXd& x, const Eigen::VectorXd& state) = 0;
  /// Appends the values, one per name of its MetricDef, in that order.
  virtual void Values(std::vector<double>& out) const = 0;
};

/// Names of some metrics (declared once, here) and how to accumulate them for a world layout.
struct MetricDef {
  std::vector<std::string> names;
  std::function<std::unique_ptr<MetricGroup>(const StateLayout&)> make;
};

/// A robot kind's parameters, bound once from a trial's parameter set.
class RobotConfig {
 public:
  virtual ~RobotConfig() = default;
  /// The trial's world; its noise comes from `rng`.
  virtual std::unique_ptr<robots::World> MakeWorld(Rng& rng) const = 0;
  /// Metrics besides pred_error (which every trial has), in column order.
  virtual std::vector<MetricDef> Metrics() const = 0;
  /// The coverage grid of a mobile robot; none for the others.
  virtual std::optional<CoverageGrid> Coverage() const { return std::nullopt; }
};

/// A model kind's parameters, bound once.
class ModelConfig {
 public:
  virtual ~ModelConfig() = default;
  /// A model of n sensors and m motors; its random numbers (e.g. a reservoir) from `rng`.
  virtual std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& rng) const = 0;
};

/// A controller kind's parameters, bound once.
class ControllerConfig {
 public:
  virtual ~ControllerConfig() = default;
  /// A controller of n sensors and m motors. `model` is the trial's model config (null for
  /// controllers without one); random numbers from `rng`.
  virtual std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                               Rng& rng) const = 0;
};

/// A default trajectory plot of a robot kind for `homeo report` (thesis Figs 3.2, 3.6, 4.3).
struct TrajectoryPlotDef {
  std::string x;               ///< trajectory series or "t"
  std::vector<std::string> y;  ///< one or more series
  bool cells = false;          ///< shade the visited coverage cells
  std::string title;
  std::vector<std::string> group_if_swept;  ///< one panel per value of these, when swept
  double x_period = 0.0;                    ///< x wraps with this period (PlotSpec::x_period)
};

/// One row of the table of kinds.
template <class Config>
struct Kind {
  std::string name;
  /// Its fields (full paths, e.g. "robot.length") with defaults, types, ranges, units, docs.
  std::function<std::vector<FieldDef>()> fields;
  /// Its typed configuration from a resolved parameter set.
  std::function<std::shared_ptr<const Config>(const ParamSet&)> bind;
};

struct RobotKind : Kind<RobotConfig> {
  std::optional<TrajectoryPlotDef> plot;
  /// Metric names besides pred_error (from the config of the default parameters).
  std::vector<std::string> MetricNames() const;
};
struct ControllerKind : Kind<ControllerConfig> {
  bool has_model = false;  ///< the [model] section applies
};
struct ModelKind : Kind<ModelConfig> {};

/// Every metric a trial of this robot kind reports: TrialMetricNames(), then the kind's own.
/// The metrics every trial has, first in its column order: pred_error (mean ‖ξ‖²), tle (mean
/// time-loop error ηᵀη, NULL for controllers without one), mean_abs_x and mean_abs_y (mean |x_i|
/// and |y_j| over all channels), c_diag (mean diagonal element of the controller matrix C, NULL
/// without one); all over the steps after warm-up.
const std::vector<std::string>& TrialMetricNames();
/// The metrics every trial has, as indices into TrialMetricNames() (the trial accumulates them in
/// an array indexed by these, so names and values cannot drift apart).
enum TrialMetric : std::size_t { kPredError, kTimeLoopError, kMeanAbsX, kMeanAbsY, kCDiag, kTrialMetricCount };
/// Its column name; a switch without default, so a new enumerator without a name is a warning
/// (an error with HOMEO_WERROR).
const char* TrialMetricName(TrialMetric metric);

std::vector<std::string> MetricNames(const RobotKind& kind);

/// The kinds in registration order (the built-in ones first, in registry.cc's order).
std::vector<std::shared_ptr<const RobotKind>> RobotKinds();
std::vector<std::shared_ptr<const ControllerKind>> ControllerKinds();
std::vector<std::shared_ptr<const ModelKind>> ModelKinds();
/// The kind of this name, or null.
std::shared_ptr<const RobotKind> FindRobotKind(const std::string& name);
std::shared_ptr<const ControllerKind> FindControllerKind(const std::string& name);
std::shared_ptr<const ModelKind> FindModelKind(const std::string& name);

/// Changes whenever a kind is registered or unregistered (the schema is rebuilt then).
std::uint64_t RegistryGeneration();

/// An extra kind registered for the lifetime of this handle (tests, experiments). Registering
/// a name that exists throws std::logic_error. Register before parsing specs that use it.
class KindRegistration {
 public:
  KindRegistration() = default;
  explicit KindRegistration(std::function<void()> undo) : undo_(std::move(undo)) {}
  KindRegistration(KindRegistration&& o) noexcept : undo_(std::move(o.undo_)) { o.undo_ = nullptr; }
  KindRegistration& operator=(KindRegistration&&) = delete;
  KindRegistration(const KindRegistration&) = delete;
  ~KindRegistration() {
    if (undo_) undo_();
  }

 private:
  std::function<void()> undo_;
};
[[nodiscard]] KindRegistration RegisterRobotKind(RobotKind kind);
[[nodiscard]] KindRegistration RegisterControllerKind(ControllerKind kind);
[[nodiscard]] KindRegistration RegisterModelKind(ModelKind kind);

// ---- Helpers for writing a kind in one file --------------------------------------------------

/// A config that holds its parameter struct P.
template <class P, class Base>
class ConfigOf : public Base {
 public:
  using Params = P;
  explicit ConfigOf(P p) : params(std::move(p)) {}
  P params;
};
template <class P>
using RobotConfigOf = ConfigOf<P, RobotConfig>;
template <class P>
using ModelConfigOf = ConfigOf<P, ModelConfig>;
template <class P>
using ControllerConfigOf = ConfigOf<P, ControllerConfig>;

/// The kind entry of config class C (a ConfigOf<P, ...>) in section `section` whose parameter
/// struct P is described by `visit(archive, P&)`.
template <class K, class C, class V>
K MakeKind(const std::string& section, const std::string& name, V visit, typename C::Params init = {}) {
  using P = typename C::Params;
  K k;
  k.name = name;
  k.fields = [=] { return CollectFields<P>(section + ".", name, visit); };
  k.bind = [=](const ParamSet& s) { return std::make_shared<const C>(BindFields<P>(s, section + ".", visit, init)); };
  return k;
}

}  // namespace homeo::engine
