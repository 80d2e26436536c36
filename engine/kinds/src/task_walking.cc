// The walking tasks: the same keys, episodes and speed reward, two bodies for the agent.
//
// task.kind = "virtual_leg": walking with one virtual leg (thesis Sec 5.3, the wentelteefje's
// task; docs/rl.md "Walking with a virtual leg"). The agent has a body of two degrees of freedom:
// one two-axis leg, whose vertical and horizontal commands go unchanged to the legs of tripod A
// (front left, middle right, rear left) and negated to those of tripod B (front right, middle
// left, rear right), so the six legs move in a tripod pattern; every other motor (the
// wentelteefje's spine) is held at 0. The agent senses the front-left leg's two hip angles,
// which are also the RL state.
//
// task.kind = "walk": the whole robot is the agent's body (thesis Sec 5.4's gait matrices); the
// RL state is the reward itself, or with state = "joints" each hip axis' (angle, rate) sensor
// pair, one part per joint, and the agent senses the 12 angles (Sec 5.5.2.2's hexapod).
//
// Reward (both): the robot's speed over v_ref, low-passed and clipped.

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "homeo/kinds/registry.h"
#include "homeo/robots/world.h"

namespace homeo::engine::kinds {
namespace {

struct WalkingParams {
  int episodes = 900;
  double episode_time = 20.0;
  double rl_step = 0.02;
  std::string reward = "com_speed";
  std::string state = "reward";
  bool walk = false;  // not a key: which kind these are (the state key is walk's only)
  double v_ref = 0.3;
  double speed_tau = 1.0;
  double goal_reward = 0.5;
  double start_range = 0.5;
  double settle_time = 0.5;
  double success_time = 10.0;
  int criterion = 10;
  int late_episodes = 50;
  int record_every = 50;
  int map_points = 61;

  template <class V>
  void Visit(V& v) {
    v.Int("episodes", episodes, 1, 10000000, "",
          "episodes per learning run (the learner carries over, the world resets; virtual_leg: 900 × 20 s = 300 "
          "min, thesis Fig 5.2; walk: the 6 phases of controller.kind = \"gait_matrix\")");
    v.Real("episode_time", episode_time, 0.02, 1e5, "s", "length of an episode (virtual_leg 20 s, walk 600 s)");
    v.Real("rl_step", rl_step, 0.01, 1, "s",
           "RL step Δt, a multiple of the 0.01 s control period (the command is held for rl_step/0.01 periods)");
    v.Choice("reward", reward, {"com_speed", "abs_forward", "forward"},
             "r = clip(v / v_ref): \"com_speed\", the horizontal speed of the centre of mass (the wentelteefje's "
             "world/com; the hexapod's trunk), r in [0, 1] (thesis Sec 5.3: proportional to |centre-of-mass "
             "velocity|); \"abs_forward\", |speed along the trunk's forward axis|, r in [0, 1] (Sec 5.5.2.2); "
             "\"forward\", that speed signed, r in [−1, 1] (Sec 5.4); the last two need a robot with "
             "world/velocity v_forward (the hexapod); virtual_leg's default com_speed, walk's forward");
    if (walk)
      v.Choice(
          "state", state, {"reward", "joints"},
          "the RL state: \"reward\", the reward itself (one number); \"joints\", each hip axis' angle "
          "and rate sensor, (θ_j, ω_j) for j = 1..12, one 2-D part per joint (thesis Sec 5.5.2.2; the hexapod with "
          "robot.sense_rates = true), and the agent's sensors are then the 12 angles");
    v.Real("v_ref", v_ref, 1e-4, 100, "m/s",
           "speed of reward 1 (0.3: above the 0.1-0.25 m/s that random tripod commands give the hexapod)");
    v.Real("speed_tau", speed_tau, 0, 100, "s",
           "the velocity is low-passed with this time constant before the reward takes its size, so that rocking "
           "in place earns less than moving on (1 s; 0: the instantaneous velocity)");
    v.Real("goal_reward", goal_reward, -1, 1, "",
           "t_up counts the time with the reward at least this (0.5: half of v_ref)");
    v.Real("start_range", start_range, 0, 1, "",
           "episode start: the agent's motor targets (virtual_leg: the virtual leg's two) are drawn uniform in "
           "±start_range and held for settle_time before the episode's clock starts (virtual_leg 0.5, walk 0: the "
           "resting pose)");
    v.Real("settle_time", settle_time, 0, 100, "s", "the held start pose's time before the first RL step (0.5 s)");
    v.Real("success_time", success_time, 0, 1e5, "s", "an episode succeeds when its t_up exceeds this (10 s)");
    v.Int("criterion", criterion, 1, 1000000, "",
          "episodes_to_criterion: the episodes run until this many have succeeded (10)");
    v.Int("late_episodes", late_episodes, 1, 1000000, "", "late_t_up: mean t_up over this many last episodes (50)");
    v.Int("record_every", record_every, 0, 1000000, "episodes",
          "trajectory rows of episode 0, every k-th and the last one, with value and policy maps at each (0: none; "
          "virtual_leg 50, walk 1)");
    v.Int("map_points", map_points, 2, 1001, "", "value and policy maps: points per state axis");
  }
};

// Where the legs are in a robot's sensor and motor vectors, found by name: leg L has a vertical
// axis named L_updown (hexapod) or L_lift (wentelteefje servo legs) and a horizontal one,
// L_frontback or L_swing; motors carry the prefix "servo_".
struct LegMap {
  std::vector<Eigen::Index> vertical, horizontal;           // motor indices, legs in order
  std::vector<double> sign;                                 // +1 tripod A, −1 tripod B
  Eigen::Index sense_vertical = -1, sense_horizontal = -1;  // the front-left leg's sensors
};

LegMap FindLegs(const robots::World& world) {
  static const char* legs[6] = {"front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"};
  static const double tripod[6] = {+1, -1, -1, +1, +1, -1};
  const auto sensors = world.SensorNames(), motors = world.MotorNames();
  auto find = [](const std::vector<std::string>& names, const std::string& a, const std::string& b) -> Eigen::Index {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == a || names[i] == b) return static_cast<Eigen::Index>(i);
    return -1;
  };
  LegMap map;
  for (int l = 0; l < 6; ++l) {
    const std::string leg = legs[l];
    const Eigen::Index v = find(motors, "servo_" + leg + "_updown", "servo_" + leg + "_lift");
    const Eigen::Index h = find(motors, "servo_" + leg + "_frontback", "servo_" + leg + "_swing");
    if (v < 0 || h < 0)
      throw std::invalid_argument(
          "task.kind = \"virtual_leg\" needs six two-axis servo legs (the hexapod, or the wentelteefje with "
          "robot.legs = \"servo\"); this robot has no motors servo_" +
          leg + "_updown/_lift and _frontback/_swing");
    map.vertical.push_back(v);
    map.horizontal.push_back(h);
    map.sign.push_back(tripod[l]);
  }
  map.sense_vertical = find(sensors, "front_left_updown", "front_left_lift");
  map.sense_horizontal = find(sensors, "front_left_frontback", "front_left_swing");
  if (map.sense_vertical < 0 || map.sense_horizontal < 0)
    throw std::invalid_argument("task.kind = \"virtual_leg\": the robot does not sense its front-left leg's angles");
  return map;
}

// The speed reward of both tasks: the velocity low-passed over speed_tau from the episode's first
// observation on, its size (or signed forward part) over v_ref, clipped; and t_up, the time with
// the reward at least goal_reward.
class SpeedReward {
 public:
  SpeedReward(const WalkingParams& p, Eigen::Index a, Eigen::Index b)
      : p_(p),
        a_(a),
        b_(b),
        kind_(p.reward == "com_speed"     ? kSpeed
              : p.reward == "abs_forward" ? kAbs
                                          : kSigned) {}
  void Reset() {
    first_ = true;
    t_up_ = 0;
  }
  double Observe(const Eigen::VectorXd& state) {
    const double k = p_.speed_tau > 0 ? std::min(1.0, p_.rl_step / p_.speed_tau) : 1.0;
    if (first_) {
      va_ = state[a_], vb_ = state[b_];
    } else {
      va_ += k * (state[a_] - va_);
      vb_ += k * (state[b_] - vb_);
    }
    const double v = kind_ == kSpeed ? std::hypot(va_, vb_) : kind_ == kAbs ? std::abs(va_) : va_;
    const double r = std::clamp(v / p_.v_ref, kind_ == kSigned ? -1.0 : 0.0, 1.0);
    if (!first_ && r >= p_.goal_reward) t_up_ += p_.rl_step;
    first_ = false;
    return r;
  }
  double GoalTime() const { return t_up_; }
  void VisitState(learners::StateArchive& a) {
    a.Tag("speed_reward");
    a(first_);
    a(t_up_);
    a(va_);
    a(vb_);
  }

 private:
  enum Kind { kSpeed, kAbs, kSigned };
  WalkingParams p_;     // its own copy: a task may be moved or copied
  Eigen::Index a_, b_;  // the speed's columns: (vx, vy) for com_speed, v_forward twice otherwise
  Kind kind_;
  bool first_ = true;
  double t_up_ = 0, va_ = 0, vb_ = 0;
};

/// A world of the robot whose agent motors start at targets uniform in ±start_range (mapped onto
/// the robot's motors by `map`), held for settle_time.
template <class Map>
std::unique_ptr<robots::World> StartWorld(const WalkingParams& p, const RobotConfig& robot, int agent_motors,
                                          int motors, Rng& world_rng, Rng& task_rng, Map map) {
  auto world = robot.MakeWorld(world_rng);
  Eigen::VectorXd start(agent_motors), y(motors);
  for (Eigen::Index j = 0; j < start.size(); ++j) start[j] = task_rng.Uniform(-p.start_range, p.start_range);
  map(start, y);
  for (long long k = 0, n = std::llround(p.settle_time / robots::kControlPeriod); k < n; ++k) world->Act(y);
  return world;
}

class VirtualLeg final : public Task {
 public:
  VirtualLeg(const WalkingParams& p, const RobotConfig& robot, LegMap legs, int motors, Eigen::Index speed_a,
             Eigen::Index speed_b)
      : p_(p), robot_(robot), legs_(std::move(legs)), motors_(motors), reward_(p_, speed_a, speed_b) {}

  std::unique_ptr<robots::World> StartEpisode(Rng& world_rng, Rng& task_rng) override {
    reward_.Reset();
    return StartWorld(p_, robot_, 2, motors_, world_rng, task_rng,
                      [this](const Eigen::VectorXd& a, Eigen::VectorXd& y) { MapMotors(a, y); });
  }

  void Observe(const Eigen::VectorXd& state, const Eigen::VectorXd& sensors, Eigen::VectorXd& s, double& r) override {
    s[0] = sensors[legs_.sense_vertical];
    s[1] = sensors[legs_.sense_horizontal];
    r = reward_.Observe(state);
  }

  bool Failed() const override { return false; }
  double GoalTime() const override { return reward_.GoalTime(); }
  void VisitState(learners::StateArchive& a) override {
    a.Tag("virtual_leg");
    reward_.VisitState(a);
  }
  int AgentSensors(int) const override { return 2; }
  int AgentMotors(int) const override { return 2; }
  void MapSensors(const Eigen::VectorXd& robot, Eigen::VectorXd& agent) const override {
    agent.resize(2);
    agent << robot[legs_.sense_vertical], robot[legs_.sense_horizontal];
  }
  void MapMotors(const Eigen::VectorXd& agent, Eigen::VectorXd& robot) const override {
    robot.setZero(motors_);
    for (std::size_t l = 0; l < legs_.sign.size(); ++l) {
      robot[legs_.vertical[l]] = legs_.sign[l] * agent[0];
      robot[legs_.horizontal[l]] = legs_.sign[l] * agent[1];
    }
  }

 private:
  WalkingParams p_;
  const RobotConfig& robot_;
  LegMap legs_;
  int motors_;
  SpeedReward reward_;
};

constexpr int kHexapodJoints = 12;

class Walk final : public Task {
 public:
  Walk(const WalkingParams& p, const RobotConfig& robot, int motors, Eigen::Index speed_a, Eigen::Index speed_b)
      : p_(p), robot_(robot), motors_(motors), joints_(p.state == "joints"), reward_(p_, speed_a, speed_b) {}

  std::unique_ptr<robots::World> StartEpisode(Rng& world_rng, Rng& task_rng) override {
    reward_.Reset();
    return StartWorld(p_, robot_, motors_, motors_, world_rng, task_rng,
                      [](const Eigen::VectorXd& a, Eigen::VectorXd& y) { y = a; });
  }
  void Observe(const Eigen::VectorXd& state, const Eigen::VectorXd& sensors, Eigen::VectorXd& s, double& r) override {
    r = reward_.Observe(state);
    if (!joints_) {
      s[0] = r;
      return;
    }
    for (int j = 0; j < kHexapodJoints; ++j) {  // (θ_j, ω_j) side by side: joint j's part
      s[2 * j] = sensors[j];
      s[2 * j + 1] = sensors[kHexapodJoints + j];
    }
  }
  bool Failed() const override { return false; }
  double GoalTime() const override { return reward_.GoalTime(); }
  void VisitState(learners::StateArchive& a) override {
    a.Tag(joints_ ? "walk/joints" : "walk");
    reward_.VisitState(a);
  }
  int AgentSensors(int n) const override { return joints_ ? kHexapodJoints : n; }
  void MapSensors(const Eigen::VectorXd& robot, Eigen::VectorXd& agent) const override {
    if (joints_)
      agent = robot.head(kHexapodJoints);
    else
      agent = robot;
  }

 private:
  WalkingParams p_;
  const RobotConfig& robot_;
  int motors_;
  bool joints_;
  SpeedReward reward_;
};

/// The config of either walking task: the rl_step check, the speed's columns and the rules.
template <bool kVirtualLeg>
class WalkingConfig final : public TaskConfigOf<WalkingParams> {
 public:
  explicit WalkingConfig(WalkingParams p) : TaskConfigOf<WalkingParams>(std::move(p)) {
    const WalkingParams& params = this->params;
    const double k = params.rl_step / robots::kControlPeriod;
    if (std::abs(k - std::round(k)) > 1e-9)
      throw std::invalid_argument("task.rl_step must be a multiple of the 0.01 s control period, found " +
                                  std::to_string(params.rl_step));
  }
  std::unique_ptr<Task> MakeTask(const RobotConfig& robot, const StateLayout& layout) const override {
    const WalkingParams& params = this->params;
    Rng scratch(0);  // a world only for its names (draws nothing from the trial's streams)
    const auto world = robot.MakeWorld(scratch);
    auto has = [&](const char* dataset) {
      return std::any_of(layout.groups().begin(), layout.groups().end(),
                         [&](const robots::StateGroup& g) { return g.dataset == dataset; });
    };
    Eigen::Index a, b;
    if (params.reward == "com_speed") {
      const std::string d = has("world/com") ? "world/com" : "world/velocity";
      a = layout.Column(d, "vx");
      b = layout.Column(d, "vy");
    } else {
      if (!has("world/velocity"))
        throw KeyError("task.reward",
                       "expected \"com_speed\" for a robot that does not record its forward speed "
                       "(world/velocity v_forward: the hexapod has it), found \"" +
                           params.reward + "\"");
      a = b = layout.Column("world/velocity", "v_forward");
    }
    if (!kVirtualLeg && params.state == "joints") {
      const auto names = world->SensorNames();
      const bool ok = names.size() == 2 * kHexapodJoints && world->MotorCount() == kHexapodJoints &&
                      std::all_of(names.begin() + kHexapodJoints, names.end(), [](const std::string& n) {
                        return n.size() > 5 && n.compare(n.size() - 5, 5, "_rate") == 0;
                      });
      if (!ok)
        throw KeyError("task.state",
                       "expected a robot of 12 joint angles, their 12 rates and 12 motors for \"joints\" (the hexapod "
                       "with robot.sense_rates = true), found " +
                           std::to_string(names.size()) + " sensors and " + std::to_string(world->MotorCount()) +
                           " motors");
    }
    if (!kVirtualLeg) return std::make_unique<Walk>(params, robot, world->MotorCount(), a, b);
    return std::make_unique<VirtualLeg>(params, robot, FindLegs(*world), world->MotorCount(), a, b);
  }
  std::vector<StateAxis> State() const override {
    if (!kVirtualLeg && this->params.state == "joints") {
      std::vector<StateAxis> axes;
      for (int j = 0; j < kHexapodJoints; ++j) {
        axes.push_back({"angle" + std::to_string(j), -1.0, 1.0, false, j});
        axes.push_back({"rate" + std::to_string(j), -1.0, 1.0, false, j});
      }
      return axes;
    }
    if (!kVirtualLeg) return {{"reward", -1.0, 1.0, false}};
    return {{"vertical", -1.0, 1.0, false}, {"horizontal", -1.0, 1.0, false}};
  }
  EpisodeRules Rules() const override {
    const WalkingParams& params = this->params;
    EpisodeRules r;
    r.episodes = params.episodes;
    r.control_steps = static_cast<int>(std::lround(params.rl_step / robots::kControlPeriod));
    r.steps = std::llround(params.episode_time / params.rl_step);
    r.penalty_steps = 0;
    r.penalty_reward = 0;
    r.success_time = params.success_time;
    r.criterion = params.criterion;
    r.late_episodes = params.late_episodes;
    r.record_every = params.record_every;
    r.map_points = params.map_points;
    return r;
  }
};

}  // namespace

TaskKind VirtualLegTaskKind() {
  auto k = MakeKind<TaskKind, WalkingConfig<true>>("task", "virtual_leg", [](auto& v, auto& p) { p.Visit(v); });
  k.robots = {"hexapod", "wentelteefje"};
  return k;
}

TaskKind WalkTaskKind() {
  WalkingParams init;
  init.episodes = 6;
  init.episode_time = 600.0;
  init.reward = "forward";
  init.start_range = 0.0;
  init.record_every = 1;
  init.walk = true;
  auto k = MakeKind<TaskKind, WalkingConfig<false>>(
      "task", "walk", [](auto& v, auto& p) { p.Visit(v); }, init);
  k.robots = {"hexapod", "wentelteefje"};
  return k;
}

}  // namespace homeo::engine::kinds
