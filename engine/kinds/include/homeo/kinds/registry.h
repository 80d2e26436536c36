#pragma once
// The table of kinds: one entry per robot, controller, model and task kind. The spec schema (and so
// the parser, the defaults and docs/spec.md), the plan's typed trial configurations, the result
// columns, the report's default plots and the benchmark all iterate this table; nothing else
// in homeo names a kind. Adding a kind is one file (its parameter struct's visitor, its config
// class with the factory) plus one line in registry.cc's list (or a RegisterRobotKind call).

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/kinds/fields.h"
#include "homeo/learners/agent.h"
#include "homeo/learners/controller.h"
#include "homeo/learners/model.h"
#include "homeo/learners/state.h"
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

/// One dimension of a task's RL state: its name, range and whether it wraps (an angle).
struct StateAxis {
  std::string name;
  double lo = -1, hi = 1;
  bool periodic = false;
  /// Axes of one group form one part of a factored network (a per-joint basis, docs/rl.md "HK-RL
  /// on the hexapod"); when every axis is in group 0 the network is one product over all of them.
  int group = 0;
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

/// The episode protocol of a learning run, as its task sets it (docs/rl.md "Tasks and episodes").
struct EpisodeRules {
  int episodes = 1;                ///< episodes per learning run
  int control_steps = 2;           ///< control periods (0.01 s) per RL step; the command is held
  std::int64_t steps = 1000;       ///< RL steps per episode
  std::int64_t penalty_steps = 0;  ///< after a failure: RL steps with the penalty reward, then the end
  double penalty_reward = -1;
  double success_time = 10;  ///< an episode succeeds when its t_up exceeds this (s)
  int criterion = 10;        ///< episodes_to_criterion: episodes until this many have succeeded
  int late_episodes = 50;    ///< late_t_up: mean t_up over this many last episodes
  int record_every = 10;     ///< trajectory rows of episode 0, every k-th and the last
  int map_points = 61;       ///< value and policy maps: points per state axis (2-D states)
  double Dt() const;         ///< RL step Δt = control_steps · 0.01 s
};

/// A controller kind's parameters, bound once.
class ControllerConfig {
 public:
  virtual ~ControllerConfig() = default;
  /// A controller of n sensors and m motors. `model` is the trial's model config (null for
  /// controllers without one); random numbers from `rng`.
  virtual std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                               Rng& rng) const = 0;
  /// The agent of a learning run (controller kinds with `episodic`): n sensors, m motors, the
  /// task's state space and RL step. The others throw std::logic_error.
  virtual std::unique_ptr<learners::EpisodicAgent> MakeAgent(int n, int m, const std::vector<StateAxis>& state,
                                                             double dt, const ModelConfig* model, Rng& rng) const;
  /// An episodic controller's parameters that do not fit the task's episode rules (its RL step,
  /// its number of episodes): the parameter's path and why (the spec refuses it); none by default.
  struct Misfit {
    std::string path, message;
  };
  virtual std::optional<Misfit> CheckRules(const EpisodeRules& /*rules*/) const { return std::nullopt; }
};

/// One learning run's task state: the world of each episode and the reward.
class Task {
 public:
  virtual ~Task() = default;
  /// The world of the next episode: its start state drawn from `task_rng`, its sensor noise from
  /// `world_rng`. Resets the episode's bookkeeping.
  virtual std::unique_ptr<robots::World> StartEpisode(Rng& world_rng, Rng& task_rng) = 0;
  /// At the start and after every RL step: the RL state s and the reward r from the world's
  /// state vector (its StateGroups() layout) and its sensors; accumulates t_up and checks the
  /// failure rule.
  virtual void Observe(const Eigen::VectorXd& world_state, const Eigen::VectorXd& sensors, Eigen::VectorXd& s,
                       double& r) = 0;
  /// The agent's sensors and motors when the task gives it a reduced body (a virtual limb
  /// broadcast to several real ones): their counts for a robot of n sensors and m motors, and the
  /// maps between the robot's vectors and the agent's. By default the agent has the robot's.
  virtual int AgentSensors(int n) const { return n; }
  virtual int AgentMotors(int m) const { return m; }
  virtual void MapSensors(const Eigen::VectorXd& robot, Eigen::VectorXd& agent) const { agent = robot; }
  virtual void MapMotors(const Eigen::VectorXd& agent, Eigen::VectorXd& robot) const { robot = agent; }
  /// The failure rule fired in this episode.
  virtual bool Failed() const = 0;
  /// t_up of this episode so far (s): time in the task's goal region.
  virtual double GoalTime() const = 0;
  /// Saves or loads the task's mutable state (its episode bookkeeping) for a checkpoint at an episode
  /// boundary, as EpisodicAgent::VisitState (homeo/learners/state.h); its configuration is not visited.
  virtual void VisitState(learners::StateArchive& a) = 0;
};

/// A task kind's parameters, bound once.
class TaskConfig {
 public:
  virtual ~TaskConfig() = default;
  virtual std::unique_ptr<Task> MakeTask(const RobotConfig& robot, const StateLayout& layout) const = 0;
  virtual std::vector<StateAxis> State() const = 0;
  virtual EpisodeRules Rules() const = 0;
};

/// A bad value that a kind can only find once it sees the robot (a task that needs legs the robot
/// does not have, an agent of the wrong size): the key to blame and why. Tasks and agents throw
/// it from MakeTask and MakeAgent; CheckLearningBody turns it into a spec error at that key.
class KeyError : public std::invalid_argument {
 public:
  KeyError(std::string path, const std::string& message) : std::invalid_argument(message), path_(std::move(path)) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Builds, once and without running it, the task and the agent a learning run of these configs
/// would build (from a scratch world, drawing nothing from any trial's streams), so that a robot
/// the task or the agent cannot work with is refused at spec time. Returns the key and the
/// message of the first KeyError (or other std::invalid_argument, blamed on task.kind or
/// controller.kind); none when both can be made, and none when the scratch world itself cannot be
/// built (the trial, with its own seed, reports that).
std::optional<ControllerConfig::Misfit> CheckLearningBody(const RobotConfig& robot, const ControllerConfig& controller,
                                                          const ModelConfig* model, const TaskConfig& task);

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
  bool episodic = false;   ///< it learns from a reward: the [task] section applies, trials are learning runs
};
struct ModelKind : Kind<ModelConfig> {};
struct TaskKind : Kind<TaskConfig> {
  std::vector<std::string> robots;  ///< the robot kinds it runs on
};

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
/// The metrics of a learning run (docs/rl.md), after TrialMetricNames(): episodes_to_criterion,
/// late_t_up, mean_t_up, mean_return, successes, failures.
const std::vector<std::string>& LearningMetricNames();

/// The kinds in registration order (the built-in ones first, in registry.cc's order).
std::vector<std::shared_ptr<const RobotKind>> RobotKinds();
std::vector<std::shared_ptr<const ControllerKind>> ControllerKinds();
std::vector<std::shared_ptr<const ModelKind>> ModelKinds();
std::vector<std::shared_ptr<const TaskKind>> TaskKinds();
/// The kind of this name, or null.
std::shared_ptr<const RobotKind> FindRobotKind(const std::string& name);
std::shared_ptr<const ControllerKind> FindControllerKind(const std::string& name);
std::shared_ptr<const ModelKind> FindModelKind(const std::string& name);
std::shared_ptr<const TaskKind> FindTaskKind(const std::string& name);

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
[[nodiscard]] KindRegistration RegisterTaskKind(TaskKind kind);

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
template <class P>
using TaskConfigOf = ConfigOf<P, TaskConfig>;

/// The kind entry of config class C (a ConfigOf<P, ...>) in section `section` whose parameter
/// struct P is described by `visit(archive, P&)`.
template <class K, class C, class V>
K MakeKind(const std::string& section, const std::string& name, V visit, typename C::Params init = {}) {
  using P = typename C::Params;
  K k;
  k.name = name;
  k.fields = [=] { return CollectFields<P>(section + ".", name, visit, init); };
  k.bind = [=](const ParamSet& s) { return std::make_shared<const C>(BindFields<P>(s, section + ".", visit, init)); };
  return k;
}

}  // namespace homeo::engine
