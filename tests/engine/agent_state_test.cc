// Checkpoints of learning runs (EpisodicAgent::VisitState, Task::VisitState, homeo/learners/state.h):
// for every episodic controller kind with its tasks, a run saved at an episode boundary and loaded
// into a freshly built agent and task (built from other seeds, so anything not restored differs)
// continues bit-identically: every command, V, δ and σ of every step, the value and policy at fixed
// states and every parameter matrix after every episode. Also: a blob of another shape or layout and
// a truncated blob are refused.
//
// The runs are the loop of engine/run/src/learning_run.cc with the real worlds (the pendulum, the
// hexapod), short episodes.

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/kinds/registry.h"
#include "homeo/learners/state.h"
#include "homeo/robots/physics.h"

using Eigen::VectorXd;
using homeo::Rng;
using homeo::engine::ParamSet;
using homeo::learners::StateArchive;

namespace {

struct Case {
  std::string name;
  std::string robot, controller, model, task;  // model "" for none
  ParamSet params;
  int episodes = 4;                    // episodes of the uninterrupted run
  std::vector<int> checkpoints{1, 2};  // saved after this many episodes
};

// The objects of one learning run, built as RunLearningRun builds them, from `seed`.
class LearningRun {
 public:
  LearningRun(const Case& c, std::uint64_t seed)
      : world_rng_(std::make_unique<Rng>(seed)),
        learner_rng_(std::make_unique<Rng>(homeo::MixSeed(seed, 1))),
        task_rng_(std::make_unique<Rng>(homeo::MixSeed(seed, 2))) {
    homeo::robots::PrepareThreadForPhysics();
    const auto rk = homeo::engine::FindRobotKind(c.robot);
    const auto ck = homeo::engine::FindControllerKind(c.controller);
    const auto tk = homeo::engine::FindTaskKind(c.task);
    if (!rk || !ck || !tk) throw std::logic_error("unknown kind in case " + c.name);
    robot_ = rk->bind(c.params);
    controller_ = ck->bind(c.params);
    if (!c.model.empty()) model_ = homeo::engine::FindModelKind(c.model)->bind(c.params);
    task_config_ = tk->bind(c.params);
    rules_ = task_config_->Rules();
    axes_ = task_config_->State();
    Rng scratch(0);
    const auto world = robot_->MakeWorld(scratch);
    n_ = world->SensorCount();
    m_ = world->MotorCount();
    layout_ = std::make_unique<homeo::engine::StateLayout>(world->StateGroups());
    task_ = task_config_->MakeTask(*robot_, *layout_);
    an_ = task_->AgentSensors(n_);
    am_ = task_->AgentMotors(m_);
    agent_ = controller_->MakeAgent(an_, am_, axes_, rules_.Dt(), model_.get(), *learner_rng_);
  }

  // One episode as learning_run.cc runs it; every number it produces is appended to `trace`, and
  // after the episode the probes.
  void Episode(std::vector<double>& trace) {
    auto world = task_->StartEpisode(*world_rng_, *task_rng_);
    agent_->BeginEpisode();
    VectorXd x(n_), y = VectorXd::Zero(m_), s(static_cast<Eigen::Index>(axes_.size())), state(layout_->size()), ax(an_),
                    ay = VectorXd::Zero(am_);
    double r = 0;
    world->Sense(x);
    world->State(state);
    task_->Observe(state, x, s, r);
    std::int64_t penalty = -1;
    for (std::int64_t k = 0;; ++k) {
      if (k >= rules_.steps || penalty >= rules_.penalty_steps) {
        agent_->EndEpisode(s, r);
        break;
      }
      ASSERT_TRUE(x.allFinite());
      task_->MapSensors(x, ax);
      agent_->Step(ax, s, r, ay);
      task_->MapMotors(ay, y);
      ASSERT_TRUE(y.allFinite() && agent_->Finite());
      Append(trace, y);
      Append(trace, ay);
      Append(trace, s);
      trace.push_back(r);
      trace.push_back(agent_->LastValue());
      trace.push_back(agent_->LastTdError());
      trace.push_back(agent_->LastSigma());
      for (int c = 0; c < rules_.control_steps; ++c) {
        world->Act(y);
        const auto fault = world->Check();
        ASSERT_FALSE(fault.has_value()) << fault->reason;
      }
      world->Sense(x);
      world->State(state);
      task_->Observe(state, x, s, r);
      if (penalty < 0 && task_->Failed()) penalty = 0;
      if (penalty >= 0) {
        r = rules_.penalty_reward;
        ++penalty;
      }
    }
    trace.push_back(agent_->LastValue());
    trace.push_back(agent_->LastTdError());
    trace.push_back(agent_->LastSigma());
    trace.push_back(task_->GoalTime());
    trace.push_back(task_->Failed() ? 1.0 : 0.0);
    Probe(trace);
  }

  // V and the policy at fixed states inside and outside the state box, and every parameter matrix.
  void Probe(std::vector<double>& trace) const {
    VectorXd s(static_cast<Eigen::Index>(axes_.size())), p(am_);
    for (double f : {0.1, 0.37, 0.8, 1.3}) {
      for (std::size_t d = 0; d < axes_.size(); ++d) {
        const auto& a = axes_[d];
        s[static_cast<Eigen::Index>(d)] = a.lo + (a.hi - a.lo) * (d % 2 == 0 ? f : 1 - f);
      }
      trace.push_back(agent_->Value(s));
      agent_->Policy(s, p);
      Append(trace, p);
    }
    for (const auto& nm : agent_->Parameters()) {
      trace.push_back(static_cast<double>(nm.value->rows()));
      trace.push_back(static_cast<double>(nm.value->cols()));
      trace.insert(trace.end(), nm.value->data(), nm.value->data() + nm.value->size());
    }
  }

  // The checkpoint: what the engine keeps besides the agent and the task (the world's and the task's
  // streams; the learner's stream the agent visits itself), then the agent and the task.
  void Visit(StateArchive& a) {
    a(*world_rng_);
    a(*task_rng_);
    agent_->VisitState(a);
    task_->VisitState(a);
  }
  std::string Save() {
    auto a = StateArchive::Saver();
    Visit(a);
    return a.Blob();
  }
  void Load(std::string blob) {
    auto a = StateArchive::Loader(std::move(blob));
    Visit(a);
    a.Done();
  }

  homeo::learners::EpisodicAgent& agent() { return *agent_; }
  const Eigen::MatrixXd& Param(const std::string& name) const {
    for (const auto& nm : agent_->Parameters())
      if (nm.name == name) return *nm.value;
    throw std::logic_error("no parameter " + name);
  }

 private:
  static void Append(std::vector<double>& t, const VectorXd& v) { t.insert(t.end(), v.data(), v.data() + v.size()); }

  std::shared_ptr<const homeo::engine::RobotConfig> robot_;
  std::shared_ptr<const homeo::engine::ControllerConfig> controller_;
  std::shared_ptr<const homeo::engine::ModelConfig> model_;
  std::shared_ptr<const homeo::engine::TaskConfig> task_config_;
  homeo::engine::EpisodeRules rules_;
  std::vector<homeo::engine::StateAxis> axes_;
  int n_ = 0, m_ = 0, an_ = 0, am_ = 0;
  // The generators live as long as the agent that refers to its stream.
  std::unique_ptr<Rng> world_rng_, learner_rng_, task_rng_;
  std::unique_ptr<homeo::engine::StateLayout> layout_;
  std::unique_ptr<homeo::engine::Task> task_;
  std::unique_ptr<homeo::learners::EpisodicAgent> agent_;
};

// Index of the first element whose bits differ (or the shorter length), -1 if none.
long FirstDifference(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::bit_cast<std::uint64_t>(a[i]) != std::bit_cast<std::uint64_t>(b[i])) return static_cast<long>(i);
  return a.size() == b.size() ? -1 : static_cast<long>(n);
}

// A runs c.episodes episodes, saving at each checkpoint; each save is loaded into a run built from
// another seed, which runs the remaining episodes. Every episode's trace must match A's bit for bit.
// Also checks that the run from the other seed does differ without the load (the check can fail).
void CheckResume(const Case& c) {
  SCOPED_TRACE(c.name);
  LearningRun a(c, 11);
  std::vector<std::vector<double>> traces;
  std::vector<std::string> blobs(static_cast<std::size_t>(c.episodes) + 1);
  for (int ep = 0; ep < c.episodes; ++ep) {
    traces.emplace_back();
    a.Episode(traces.back());
    if (::testing::Test::HasFatalFailure()) return;
    for (int k : c.checkpoints)
      if (k == ep + 1) blobs[static_cast<std::size_t>(k)] = a.Save();
  }
  for (int k : c.checkpoints) {
    SCOPED_TRACE("checkpoint after episode " + std::to_string(k));
    LearningRun b(c, 987654321);
    b.Load(blobs[static_cast<std::size_t>(k)]);
    EXPECT_EQ(b.Save(), blobs[static_cast<std::size_t>(k)]) << "saving the loaded run gives the same blob";
    for (int ep = k; ep < c.episodes; ++ep) {
      std::vector<double> t;
      b.Episode(t);
      if (::testing::Test::HasFatalFailure()) return;
      const auto& ref = traces[static_cast<std::size_t>(ep)];
      const long at = FirstDifference(ref, t);
      ASSERT_EQ(at, -1) << "episode " << ep << ": element " << at << " of " << ref.size() << " differs: "
                        << (at < static_cast<long>(ref.size()) ? ref[static_cast<std::size_t>(at)] : 0.0) << " vs "
                        << (at < static_cast<long>(t.size()) ? t[static_cast<std::size_t>(at)] : 0.0);
    }
  }
  // Not loaded, the run from the other seed does not give A's episodes (for a learner at all).
  if (c.controller != "energy_pump") {
    LearningRun b(c, 987654321);
    std::vector<double> t;
    b.Episode(t);
    for (int ep = 1; ep < c.episodes; ++ep) {
      t.clear();
      b.Episode(t);
    }
    EXPECT_NE(FirstDifference(traces.back(), t), -1) << "the other seed should give another run";
  }
}

// The pendulum swing-up, short: 1 s episodes of 50 RL steps, the penalty 0.2 s.
ParamSet SwingUp(ParamSet p) {
  p["task.episode_time"] = 1.0;
  p["task.penalty_time"] = 0.2;
  p["task.failure_turns"] = 1.0;  // so that some episodes fail and get the penalty
  p["task.episodes"] = std::int64_t{4};
  return p;
}

const char* kModels[] = {"linear", "rls", "esn", "lwr", "rtrl"};

// Model variants beyond each kind's defaults: the extended linear model, the ESN's RLS readout, the
// sensor-kernel LWR.
std::vector<std::pair<std::string, ParamSet>> ModelVariants() {
  std::vector<std::pair<std::string, ParamSet>> v;
  for (const char* m : kModels) v.push_back({m, {}});
  v.push_back({"linear", {{"model.extended", true}, {"model.damping", 1e-3}}});
  v.push_back({"esn", {{"model.rls_readout", true}, {"model.units", std::int64_t{30}}}});
  v.push_back({"lwr", {{"model.kernel", std::string("sensor")}, {"model.s_fixed", 0.05}}});
  v.push_back({"lwr", {{"model.kernel", std::string("sensor")}, {"model.same_step_pairs", true}}});
  return v;
}

std::string Describe(const std::string& model, const ParamSet& extra) {
  std::string s = model;
  for (const auto& [k, v] : extra) s += " " + k + "=" + homeo::engine::ValueText(v);
  return s;
}

}  // namespace

TEST(AgentState, ActorCriticOnTheSwingUpResumesBitIdentically) {
  for (const char* noise : {"white", "per_step"}) {
    Case c{"actor_critic swing_up " + std::string(noise),
           "pendulum",
           "actor_critic",
           "",
           "swing_up",
           SwingUp({{"controller.init_weights", 0.1}, {"controller.noise", std::string(noise)}})};
    c.checkpoints = {1, 3};
    CheckResume(c);
  }
}

TEST(AgentState, EnergyPumpResumesBitIdentically) {
  Case c{"energy_pump swing_up", "pendulum", "energy_pump", "", "swing_up", SwingUp({})};
  c.checkpoints = {2};
  CheckResume(c);
}

// HK-RL with every model kind (and the variants of their state: extended, RLS readout, sensor kernel).
TEST(AgentState, HkActorCriticDualResumesBitIdenticallyWithEveryModel) {
  for (const auto& [model, extra] : ModelVariants()) {
    ParamSet p = SwingUp({{"controller.mode", std::string("dual")},
                          {"controller.init_weights", 0.1},
                          {"controller.eps_c", 0.1},
                          {"controller.cause_aware", 0.01},
                          {"model.eps_a", 0.05}});
    for (const auto& [k, v] : extra) p[k] = v;
    CheckResume(
        {"hk_actor_critic dual " + Describe(model, extra), "pendulum", "hk_actor_critic", model, "swing_up", p});
    p["controller.probe_tau"] = 0.5;  // the centred probe carries its running mean
    CheckResume({"hk_actor_critic dual probe_tau " + Describe(model, extra), "pendulum", "hk_actor_critic", model,
                 "swing_up", p});
  }
}

// Pre-training across the switch (at 1.5 s, in the second episode): checkpoints before and after it.
TEST(AgentState, HkActorCriticPretrainResumesBitIdenticallyAcrossTheSwitchWithEveryModel) {
  for (const auto& [model, extra] : ModelVariants()) {
    for (const char* threshold : {"zero", "mean_visited"}) {
      ParamSet p = SwingUp({{"controller.mode", std::string("pretrain")},
                            {"controller.pretrain_time", 1.5},
                            {"controller.prop_threshold", std::string(threshold)},
                            {"controller.eps_c", 0.1},
                            {"model.eps_a", 0.05},
                            {"controller.learn_start", 0.3}});
      for (const auto& [k, v] : extra) p[k] = v;
      Case c{"hk_actor_critic pretrain " + std::string(threshold) + " " + Describe(model, extra),
             "pendulum",
             "hk_actor_critic",
             model,
             "swing_up",
             p};
      c.checkpoints = {1, 2, 3};
      CheckResume(c);
      // The switch (75 RL steps) falls in the second episode: before checkpoint 2, after checkpoint 1.
      LearningRun run(c, 3);
      std::vector<double> t;
      run.Episode(t);
      EXPECT_TRUE(std::isnan(run.Param("rl/propagation")(0, 0))) << c.name;
      run.Episode(t);
      EXPECT_EQ(run.Param("rl/propagation")(0, 0), 75.0) << c.name;
    }
  }
}

// The walking tasks on the hexapod: the virtual leg, the walk with the reward as state, and the walk
// with the per-joint state (a factored network).
TEST(AgentState, ActorCriticAndHkActorCriticOnTheWalkingTasksResumeBitIdentically) {
  const ParamSet walk = {{"task.episode_time", 0.4},
                         {"task.episodes", std::int64_t{3}},
                         {"task.start_range", 0.3},
                         {"task.settle_time", 0.1},
                         {"controller.init_weights", 0.05}};
  auto with = [&](ParamSet extra) {
    ParamSet p = walk;
    for (const auto& [k, v] : extra) p[k] = v;
    return p;
  };
  CheckResume({"actor_critic virtual_leg", "hexapod", "actor_critic", "", "virtual_leg", with({}), 3, {1, 2}});
  CheckResume({"hk_actor_critic virtual_leg",
               "hexapod",
               "hk_actor_critic",
               "linear",
               "virtual_leg",
               with({{"controller.eps_c", 0.1}}),
               3,
               {1}});
  CheckResume({"actor_critic walk", "hexapod", "actor_critic", "", "walk", with({}), 3, {1}});
  CheckResume({"hk_actor_critic walk joints",
               "hexapod",
               "hk_actor_critic",
               "esn",
               "walk",
               with({{"robot.sense_rates", true},
                     {"task.state", std::string("joints")},
                     {"task.reward", std::string("abs_forward")},
                     {"controller.centres", std::int64_t{5}},
                     {"model.units", std::int64_t{20}}}),
               3,
               {1}});
}

// The gait-matrix schedule (designed, learned, explore ×2, reward_learned): a checkpoint at every
// phase boundary and inside the explore phase.
TEST(AgentState, GaitMatrixResumesBitIdenticallyInEveryPhase) {
  for (const char* weighting : {"as_printed", "reward_weighted_corr"}) {
    for (const char* model : {"linear", "rtrl"}) {
      const ParamSet p = {{"task.episode_time", 0.5},
                          {"task.episodes", std::int64_t{5}},
                          {"task.start_range", 0.3},
                          {"task.settle_time", 0.1},
                          {"controller.designed_episodes", std::int64_t{1}},
                          {"controller.learned_episodes", std::int64_t{1}},
                          {"controller.explore_episodes", std::int64_t{2}},
                          {"controller.reward_learned_episodes", std::int64_t{1}},
                          {"controller.tau_w", 20.0},
                          {"controller.eps_w", 0.1},
                          {"controller.weighting", std::string(weighting)},
                          {"controller.eps_c", 0.1},
                          {"model.eps_a", 0.05},
                          {"model.units", std::int64_t{6}}};
      const Case c{"gait_matrix " + std::string(weighting) + " " + model,
                   "hexapod",
                   "gait_matrix",
                   model,
                   "walk",
                   p,
                   5,
                   {1, 2, 3, 4}};
      CheckResume(c);
      // With the options against latching: restarts in progress, the guided phase's homeokinesis.
      Case opts = c;
      opts.name += " restart guided";
      opts.params["controller.restart_after"] = 0.04;
      opts.params["controller.learn_while_moving"] = true;
      opts.params["controller.reward_phase"] = std::string("guided");
      opts.params["controller.rho_learned"] = 3.0;
      CheckResume(opts);
      // The state the checkpoints carry is not trivial: W_B after the designed phase, W̄_C after exploring.
      LearningRun run(c, 3);
      std::vector<double> t;
      for (int ep = 0; ep < 4; ++ep) run.Episode(t);
      EXPECT_GT(run.Param("gait/learned").cwiseAbs().maxCoeff(), 0.0) << c.name;
      EXPECT_GT(run.Param("gait/reward_learned").cwiseAbs().maxCoeff(), 0.0) << c.name;
    }
  }
}

// A blob of an agent of another shape (another NGnet), another model or another mode is refused with
// an exception, and so is a truncated blob; a blob with bytes left over too.
TEST(AgentState, AnotherShapeAnotherLayoutAndATruncatedBlobAreRefused) {
  const Case base{"base", "pendulum", "hk_actor_critic", "linear", "swing_up", SwingUp({{"controller.eps_c", 0.1}})};
  LearningRun a(base, 1);
  std::vector<double> t;
  a.Episode(t);
  const std::string blob = a.Save();

  Case other_net = base;
  other_net.params["controller.centres"] = std::int64_t{9};
  try {
    LearningRun(other_net, 2).Load(blob);
    ADD_FAILURE() << "another network was loaded";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("81"), std::string::npos) << what;   // 9 × 9 bases expected
    EXPECT_NE(what.find("225"), std::string::npos) << what;  // 15 × 15 found
  }
  Case other_model = base;
  other_model.model = "rls";
  EXPECT_THROW(LearningRun(other_model, 2).Load(blob), std::runtime_error);
  Case other_mode = base;
  other_mode.params["controller.mode"] = std::string("pretrain");
  EXPECT_THROW(LearningRun(other_mode, 2).Load(blob), std::runtime_error);
  Case other_kind = base;
  other_kind.controller = "actor_critic";
  other_kind.model = "";
  EXPECT_THROW(LearningRun(other_kind, 2).Load(blob), std::runtime_error);

  for (std::size_t n : {std::size_t{0}, std::size_t{10}, blob.size() / 3, blob.size() - 8, blob.size() - 1})
    EXPECT_THROW(LearningRun(base, 2).Load(blob.substr(0, n)), std::runtime_error) << n << " of " << blob.size();
  EXPECT_THROW(LearningRun(base, 2).Load(blob + std::string(8, '\0')), std::runtime_error);
  EXPECT_NO_THROW(LearningRun(base, 2).Load(blob));
}
