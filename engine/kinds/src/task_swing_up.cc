// task.kind = "swing_up": Doya's pendulum swing-up with limited torque (Doya 2000; thesis Sec
// 5.5.2.1, Fig 5.8; docs/rl.md "Tasks and episodes"). RL state (θ, ω) with θ wrapped to [−π, π)
// (0 upright) and ω the true rate, both without the sensors' noise; reward cos θ; episodes of
// 20 s from a random start; an episode fails once the accumulated angle passes ±5π (2.5 turns
// the same way) and then gets the penalty reward −1 for 1 s before it ends.

#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

#include "homeo/kinds/registry.h"
#include "homeo/robots/pendulum.h"

namespace homeo::engine::kinds {
namespace {

constexpr double kPi = std::numbers::pi;

struct SwingUpParams {
  int episodes = 1000;
  double episode_time = 20.0;
  double rl_step = 0.02;
  double failure_turns = 2.5;
  double penalty_time = 1.0;
  double penalty_reward = -1.0;
  double up_angle = kPi / 4;
  double success_time = 10.0;
  int criterion = 10;
  int late_episodes = 50;
  double omega_range = 2 * kPi;
  std::string start = "uniform";
  int record_every = 50;
  int map_points = 61;

  template <class V>
  void Visit(V& v) {
    v.Int("episodes", episodes, 1, 10000000, "",
          "episodes per learning run (the learner carries over, the world resets)");
    v.Real("episode_time", episode_time, 0.02, 1e5, "s", "length of an episode that does not fail (Doya: 20 s)");
    v.Real("rl_step", rl_step, 0.01, 1, "s",
           "RL step Δt, a multiple of the 0.01 s control period: the command is held for rl_step/0.01 control "
           "periods (Doya and thesis Fig 5.8: 0.02)");
    v.Real("failure_turns", failure_turns, 0.1, 1000, "turns",
           "an episode fails when the accumulated angle passes ±2π·failure_turns (2.5: |θ| > 5π, thesis Sec 5.5.2.1)");
    v.Real("penalty_time", penalty_time, 0, 100, "s",
           "after a failure the pendulum runs on with the reward penalty_reward for this long, then the episode ends");
    v.Real("penalty_reward", penalty_reward, -100, 100, "", "reward during the penalty time (the minimum of cos θ)");
    v.Real("up_angle", up_angle, 0.01, kPi, "rad", "t_up counts the time with |θ| below this (π/4)");
    v.Real("success_time", success_time, 0, 1e5, "s", "an episode succeeds when its t_up exceeds this (10 s)");
    v.Int("criterion", criterion, 1, 1000000, "",
          "episodes_to_criterion: the episodes run until this many have succeeded (10)");
    v.Int("late_episodes", late_episodes, 1, 1000000, "", "late_t_up: mean t_up over this many last episodes (50)");
    v.Real("omega_range", omega_range, 0.1, 1000, "rad/s",
           "the learner's ω axis spans ±omega_range (thesis: 2π; Doya's value is uncertain, docs/rl.md)");
    v.Choice("start", start, {"uniform", "hanging"},
             "episode start: \"uniform\", θ₀ uniform in [−π, π) and ω₀ = 0 (Doya); \"hanging\", θ₀ = π, ω₀ = 0");
    v.Int("record_every", record_every, 0, 1000000, "episodes",
          "trajectory rows of episode 0, every k-th and the last one, with value and policy maps at each "
          "(0: none)");
    v.Int("map_points", map_points, 2, 1001, "", "value and policy maps: points per state axis");
  }
};

class SwingUp final : public Task {
 public:
  SwingUp(const SwingUpParams& p, const robots::PendulumParams& robot, Eigen::Index theta, Eigen::Index omega)
      : p_(p), robot_(robot), theta_(theta), omega_(omega) {}

  std::unique_ptr<robots::World> StartEpisode(Rng& world_rng, Rng& task_rng) override {
    robots::PendulumParams r = robot_;
    r.theta0 = p_.start == "uniform" ? task_rng.Uniform(-kPi, kPi) : kPi;
    r.omega0 = 0.0;
    first_ = true;
    failed_ = false;
    t_up_ = 0.0;
    return std::make_unique<robots::PendulumWorld>(r, world_rng);
  }

  void Observe(const Eigen::VectorXd& state, const Eigen::VectorXd& /*sensors*/, Eigen::VectorXd& s,
               double& r) override {
    double th = state[theta_];  // (−π, π]
    if (th >= kPi) th -= 2 * kPi;
    if (first_) {
      acc_ = th;
      first_ = false;
    } else {
      double d = th - last_;
      if (d > kPi) d -= 2 * kPi;
      if (d < -kPi) d += 2 * kPi;
      acc_ += d;
      if (!failed_) {
        if (std::abs(th) < p_.up_angle) t_up_ += p_.rl_step;
        if (std::abs(acc_) > 2 * kPi * p_.failure_turns) failed_ = true;
      }
    }
    last_ = th;
    s[0] = th;
    s[1] = state[omega_];
    r = std::cos(th);
  }

  bool Failed() const override { return failed_; }
  double GoalTime() const override { return t_up_; }
  void VisitState(learners::StateArchive& a) override {
    a.Tag("swing_up");
    a(first_);
    a(failed_);
    a(acc_);
    a(last_);
    a(t_up_);
  }

 private:
  SwingUpParams p_;
  robots::PendulumParams robot_;
  Eigen::Index theta_, omega_;
  bool first_ = true, failed_ = false;
  double acc_ = 0, last_ = 0, t_up_ = 0;
};

class SwingUpConfig final : public TaskConfigOf<SwingUpParams> {
 public:
  explicit SwingUpConfig(SwingUpParams p) : ConfigOf(std::move(p)) {
    const double k = params.rl_step / robots::kControlPeriod;
    if (std::abs(k - std::round(k)) > 1e-9)
      throw std::invalid_argument("task.rl_step must be a multiple of the 0.01 s control period, found " +
                                  std::to_string(params.rl_step));
  }
  std::unique_ptr<Task> MakeTask(const RobotConfig& robot, const StateLayout& layout) const override {
    const auto* pendulum = dynamic_cast<const RobotConfigOf<robots::PendulumParams>*>(&robot);
    if (!pendulum) throw std::logic_error("task.kind = \"swing_up\" needs the pendulum");
    return std::make_unique<SwingUp>(params, pendulum->params, layout.Column("world/theta"),
                                     layout.Column("world/omega"));
  }
  std::vector<StateAxis> State() const override {
    return {{"theta", -kPi, kPi, true}, {"omega", -params.omega_range, params.omega_range, false}};
  }
  EpisodeRules Rules() const override {
    EpisodeRules r;
    r.episodes = params.episodes;
    r.control_steps = static_cast<int>(std::lround(params.rl_step / robots::kControlPeriod));
    r.steps = std::llround(params.episode_time / params.rl_step);
    r.penalty_steps = std::llround(params.penalty_time / params.rl_step);
    r.penalty_reward = params.penalty_reward;
    r.success_time = params.success_time;
    r.criterion = params.criterion;
    r.late_episodes = params.late_episodes;
    r.record_every = params.record_every;
    r.map_points = params.map_points;
    return r;
  }
};

}  // namespace

TaskKind SwingUpTaskKind() {
  auto k = MakeKind<TaskKind, SwingUpConfig>("task", "swing_up", [](auto& v, auto& p) { p.Visit(v); });
  k.robots = {"pendulum"};
  return k;
}

}  // namespace homeo::engine::kinds
