#include "homeo/kinds/registry.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <stdexcept>

#include "homeo/robots/physics.h"

namespace homeo::engine {

// ---- The built-in kinds: one line each, in the order the docs and the defaults list them. ----
#define HOMEO_ROBOT_KINDS(X) X(Toy1d) X(Pendulum) X(Rover) X(Sphere) X(Hexapod) X(Wentelteefje)
#define HOMEO_CONTROLLER_KINDS(X) \
  X(Homeokinetic) X(Noise) X(Curiosity) X(ActorCritic) X(HkActorCritic) X(GaitMatrix) X(EnergyPump)
#define HOMEO_MODEL_KINDS(X) X(Linear) X(Rls) X(Lwr) X(Esn) X(Rtrl)
#define HOMEO_TASK_KINDS(X) X(SwingUp) X(VirtualLeg) X(Walk)

namespace kinds {
#define HOMEO_ROBOT(Name) RobotKind Name##RobotKind();
#define HOMEO_CONTROLLER(Name) ControllerKind Name##ControllerKind();
#define HOMEO_MODEL(Name) ModelKind Name##ModelKind();
#define HOMEO_TASK(Name) TaskKind Name##TaskKind();
HOMEO_ROBOT_KINDS(HOMEO_ROBOT)
HOMEO_CONTROLLER_KINDS(HOMEO_CONTROLLER)
HOMEO_MODEL_KINDS(HOMEO_MODEL)
HOMEO_TASK_KINDS(HOMEO_TASK)
#undef HOMEO_ROBOT
#undef HOMEO_CONTROLLER
#undef HOMEO_MODEL
#undef HOMEO_TASK
}  // namespace kinds

namespace {

std::atomic<std::uint64_t> g_generation{1};

/// One section's kinds: built-in ones first, then registered ones; guarded by a mutex so a
/// registration can happen while another thread reads (readers get shared_ptr copies).
template <class K>
class Table {
 public:
  explicit Table(std::vector<K> builtin) {
    for (auto& k : builtin) kinds_.push_back(std::make_shared<const K>(std::move(k)));
  }
  std::vector<std::shared_ptr<const K>> All() const {
    std::lock_guard<std::mutex> g(mu_);
    return kinds_;
  }
  std::shared_ptr<const K> Find(const std::string& name) const {
    std::lock_guard<std::mutex> g(mu_);
    for (const auto& k : kinds_)
      if (k->name == name) return k;
    return nullptr;
  }
  KindRegistration Add(K kind) {
    std::lock_guard<std::mutex> g(mu_);
    for (const auto& k : kinds_)
      if (k->name == kind.name) throw std::logic_error("kind \"" + kind.name + "\" is registered already");
    auto p = std::make_shared<const K>(std::move(kind));
    kinds_.push_back(p);
    ++g_generation;
    return KindRegistration([this, p] {
      std::lock_guard<std::mutex> g2(mu_);
      kinds_.erase(std::remove(kinds_.begin(), kinds_.end(), p), kinds_.end());
      ++g_generation;
    });
  }

 private:
  mutable std::mutex mu_;
  std::vector<std::shared_ptr<const K>> kinds_;
};

Table<RobotKind>& Robots() {
#define HOMEO_ROBOT(Name) kinds::Name##RobotKind(),
  static Table<RobotKind> t({HOMEO_ROBOT_KINDS(HOMEO_ROBOT)});
#undef HOMEO_ROBOT
  return t;
}
Table<ControllerKind>& Controllers() {
#define HOMEO_CONTROLLER(Name) kinds::Name##ControllerKind(),
  static Table<ControllerKind> t({HOMEO_CONTROLLER_KINDS(HOMEO_CONTROLLER)});
#undef HOMEO_CONTROLLER
  return t;
}
Table<ModelKind>& Models() {
#define HOMEO_MODEL(Name) kinds::Name##ModelKind(),
  static Table<ModelKind> t({HOMEO_MODEL_KINDS(HOMEO_MODEL)});
#undef HOMEO_MODEL
  return t;
}

Table<TaskKind>& Tasks() {
#define HOMEO_TASK(Name) kinds::Name##TaskKind(),
  static Table<TaskKind> t({HOMEO_TASK_KINDS(HOMEO_TASK)});
#undef HOMEO_TASK
  return t;
}

}  // namespace

std::unique_ptr<learners::EpisodicAgent> ControllerConfig::MakeAgent(int, int, const std::vector<StateAxis>&, double,
                                                                     const ModelConfig*, Rng&) const {
  throw std::logic_error("this controller kind does not learn from a reward (it is not episodic)");
}

double EpisodeRules::Dt() const { return control_steps * robots::kControlPeriod; }

const std::vector<std::string>& LearningMetricNames() {
  static const std::vector<std::string> names = {"episodes_to_criterion", "late_t_up", "mean_t_up",
                                                 "mean_return",           "successes", "failures"};
  return names;
}

StateLayout::StateLayout(std::vector<robots::StateGroup> groups) : groups_(std::move(groups)) {
  for (const auto& g : groups_) size_ += static_cast<Eigen::Index>(g.columns.size());
}

Eigen::Index StateLayout::Column(const std::string& dataset, const std::string& column) const {
  Eigen::Index offset = 0;
  for (const auto& g : groups_) {
    if (g.dataset == dataset)
      for (std::size_t c = 0; c < g.columns.size(); ++c)
        if (g.columns[c] == column) return offset + static_cast<Eigen::Index>(c);
    offset += static_cast<Eigen::Index>(g.columns.size());
  }
  throw std::logic_error("the world records no column \"" + column + "\" in \"" + dataset + "\"");
}

Eigen::Index StateLayout::Column(const std::string& dataset) const {
  Eigen::Index offset = 0;
  for (const auto& g : groups_) {
    if (g.dataset == dataset && g.columns.size() == 1) return offset;
    offset += static_cast<Eigen::Index>(g.columns.size());
  }
  throw std::logic_error("the world records no one-column dataset \"" + dataset + "\"");
}

std::vector<std::string> RobotKind::MetricNames() const {
  std::vector<std::string> out;
  for (const auto& d : bind(ParamSet{})->Metrics()) out.insert(out.end(), d.names.begin(), d.names.end());
  return out;
}

const char* TrialMetricName(TrialMetric metric) {
  switch (metric) {
    case kPredError:
      return "pred_error";
    case kTimeLoopError:
      return "tle";
    case kMeanAbsX:
      return "mean_abs_x";
    case kMeanAbsY:
      return "mean_abs_y";
    case kCDiag:
      return "c_diag";
    case kTrialMetricCount:
      break;
  }
  return "";
}

const std::vector<std::string>& TrialMetricNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (std::size_t i = 0; i < kTrialMetricCount; ++i) v.emplace_back(TrialMetricName(static_cast<TrialMetric>(i)));
    return v;
  }();
  return names;
}

std::vector<std::string> MetricNames(const RobotKind& kind) {
  std::vector<std::string> out = TrialMetricNames();
  for (auto& m : kind.MetricNames()) out.push_back(std::move(m));
  return out;
}

std::vector<std::shared_ptr<const RobotKind>> RobotKinds() { return Robots().All(); }
std::vector<std::shared_ptr<const ControllerKind>> ControllerKinds() { return Controllers().All(); }
std::vector<std::shared_ptr<const ModelKind>> ModelKinds() { return Models().All(); }
std::vector<std::shared_ptr<const TaskKind>> TaskKinds() { return Tasks().All(); }
std::shared_ptr<const RobotKind> FindRobotKind(const std::string& name) { return Robots().Find(name); }
std::shared_ptr<const ControllerKind> FindControllerKind(const std::string& name) { return Controllers().Find(name); }
std::shared_ptr<const ModelKind> FindModelKind(const std::string& name) { return Models().Find(name); }
std::shared_ptr<const TaskKind> FindTaskKind(const std::string& name) { return Tasks().Find(name); }
std::uint64_t RegistryGeneration() { return g_generation.load(); }
KindRegistration RegisterRobotKind(RobotKind kind) { return Robots().Add(std::move(kind)); }
KindRegistration RegisterControllerKind(ControllerKind kind) { return Controllers().Add(std::move(kind)); }
KindRegistration RegisterModelKind(ModelKind kind) { return Models().Add(std::move(kind)); }
KindRegistration RegisterTaskKind(TaskKind kind) { return Tasks().Add(std::move(kind)); }

std::optional<ControllerConfig::Misfit> CheckLearningBody(const RobotConfig& robot, const ControllerConfig& controller,
                                                          const ModelConfig* model, const TaskConfig& task) {
  robots::PrepareThreadForPhysics();
  Rng scratch(0);
  std::unique_ptr<robots::World> world;
  try {
    world = robot.MakeWorld(scratch);
  } catch (const std::invalid_argument&) {
    // A world this scratch seed cannot build (a start on a terrain box) may build with the
    // trial's own seed: that is the trial's to find out, as for every other trial.
    return std::nullopt;
  }
  const StateLayout layout(world->StateGroups());
  std::unique_ptr<Task> t;
  try {
    t = task.MakeTask(robot, layout);
  } catch (const KeyError& e) {
    return ControllerConfig::Misfit{e.path(), e.what()};
  } catch (const std::invalid_argument& e) {
    return ControllerConfig::Misfit{"task.kind", e.what()};
  }
  try {
    Rng agent_rng(0);
    controller.MakeAgent(t->AgentSensors(world->SensorCount()), t->AgentMotors(world->MotorCount()), task.State(),
                         task.Rules().Dt(), model, agent_rng);
  } catch (const KeyError& e) {
    return ControllerConfig::Misfit{e.path(), e.what()};
  } catch (const std::invalid_argument& e) {
    return ControllerConfig::Misfit{"controller.kind", e.what()};
  }
  return std::nullopt;
}

}  // namespace homeo::engine
