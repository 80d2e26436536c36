// controller.kind = "gait_matrix": the experiment of thesis Sec 5.4 (reward-weighted correlation
// learning of a gait matrix, Figs 5.3–5.6; docs/gait-matrix.md). One learning run is a schedule
// of phases, one per episode of the task (task.kind = "walk"):
//   "designed"       y = clip(g·W_D·x): the designed tripod matrix in closed loop, while eq 5.19
//                    learns the correlation matrix W_B from the loop's own (x, y);
//   "learned"        y = clip(g_B·W_B·x), W_B as the last designed phase left it;
//   "explore"        the homeokinetic controller drives, while eq 5.20 (with the reward) learns the
//                    reward-weighted matrix and eq 5.21 averages it into W̄_C;
//   "reward_learned" y = clip(g_C·W̄_C·x), W̄_C as the last explore phase left it.
// Each gain g sets the spectral radius of g·W to controller.rho (the learned ones to rho_learned
// when set). Options tried against the latching loops (docs/gait-matrix.md "Keeping the loops
// walking"): restart_after (a closed loop whose command stopped changing is restarted from random
// targets), learn_while_moving (eq 5.19 learns only while the designed loop moves) and
// reward_phase = "guided" (homeokinesis keeps driving, biased by g_C·W̄_C·x). The matrices, gains
// and restart counts are recorded at every recorded episode's end (gait/…), the homeokinetic
// matrices as hk/….

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "homeo/kinds/registry.h"
#include "homeo/learners/gait_matrix.h"
#include "homeo/learners/homeokinetic.h"

namespace homeo::engine::kinds {
namespace {

enum class Phase { kDesigned, kLearned, kExplore, kRewardLearned };

struct GaitMatrixKeys {
  int designed_episodes = 1, learned_episodes = 1, explore_episodes = 3, reward_learned_episodes = 1;
  double phi = 2 * std::numbers::pi / 50;
  double rho = 1.05;
  double tau_w = 500;
  double eps_w = 0.01;
  std::string weighting = "as_printed";
  double rho_learned = 0;
  double restart_after = 0;
  bool learn_while_moving = false;
  std::string reward_phase = "closed_loop";
  learners::HomeokineticParams hk;

  template <class V>
  void Visit(V& v) {
    v.Int("designed_episodes", designed_episodes, 0, 1000000, "episodes",
          "phase 1: the designed tripod matrix in closed loop while eq 5.19 learns W_B from the loop's (x, y) (1)");
    v.Int("learned_episodes", learned_episodes, 0, 1000000, "episodes", "phase 2: W_B in closed loop (1)");
    v.Int("explore_episodes", explore_episodes, 0, 1000000, "episodes",
          "phase 3: homeokinesis drives while eqs 5.20 and 5.21 learn the reward-weighted W̄_C (3)");
    v.Int("reward_learned_episodes", reward_learned_episodes, 0, 1000000, "episodes",
          "phase 4: W̄_C in closed loop (1); the four phases run in this order and together fill task.episodes "
          "(thesis Sec 5.4, docs/gait-matrix.md)");
    v.Real("phi", phi, -std::numbers::pi, std::numbers::pi, "rad",
           "phase advance of the designed matrix per RL step, W_D = (1/6)(s sᵀ)⊗Q(φ) (the thesis's \"minor phase "
           "shift\"; 2π/50)");
    v.Real("rho", rho, 0.01, 100, "",
           "closed-loop spectral radius: every matrix W is applied as g·W with g = rho / ρ(W) (1.05: the cycle grows "
           "until the servo range bounds it)");
    v.Real("tau_w", tau_w, 1, 1e9, "RL steps", "time constant τ_W of the sliding averages of eqs 5.19/5.20 (500)");
    v.Real("eps_w", eps_w, 1e-9, 1, "", "rate ε_W of the average W̄_C of the reward-weighted matrix (eq 5.21; 0.01)");
    v.Choice("weighting", weighting, {"as_printed", "reward_weighted_corr"},
             "the reward-weighted matrix: \"as_printed\", eq 5.20 (divided by the sd of r⁺; 0 while r⁺ does not "
             "vary); \"reward_weighted_corr\", the correlation under reward-weighted time (docs/gait-matrix.md)");
    v.Real("rho_learned", rho_learned, 0, 100, "",
           "closed-loop spectral radius of the learned matrices W_B and W̄_C (0: rho, as the designed matrix)");
    v.Real("restart_after", restart_after, 0, 1e6, "s",
           "a closed loop whose command has changed by at most 0.01 in every output for this long (latched) is "
           "restarted: the next 0.5 s hold servo targets uniform in ±0.5, drawn from the agent's generator (0: never; "
           "counted in gait/restarts)");
    v.Bool("learn_while_moving", learn_while_moving,
           "eq 5.19 learns W_B only in RL steps in which the designed loop's command changed within the last 0.5 s "
           "(false: every step of the designed phase)");
    v.Choice("reward_phase", reward_phase, {"closed_loop", "guided"},
             "phase 4: \"closed_loop\", y = clip(g_C·W̄_C·x); \"guided\", homeokinesis keeps driving and learning "
             "from where the explore phase left it, biased by the matrix: y = clip(y_HK + g_C·W̄_C·x) (Sec 5.4: the "
             "guidance matrix introduces a bias into the self-organising system)");
    hk.Visit(v);
  }
};

class GaitAgent final : public learners::EpisodicAgent {
 public:
  GaitAgent(const GaitMatrixKeys& k, std::vector<Phase> phases, std::unique_ptr<learners::HomeokineticController> hk,
            int n, int m, double dt, Rng& rng)
      : phases_(std::move(phases)),
        rho_(k.rho),
        rho_learned_(k.rho_learned > 0 ? k.rho_learned : k.rho),
        restart_steps_(k.restart_after > 0 ? std::max<long>(1, std::lround(k.restart_after / dt)) : 0),
        hold_steps_(std::max<long>(1, std::lround(kRestartHold / dt))),
        moving_steps_(std::max<long>(1, std::lround(kMovingWindow / dt))),
        learn_while_moving_(k.learn_while_moving),
        guided_(k.reward_phase == "guided"),
        rng_(rng),
        weighting_(k.weighting == "as_printed" ? learners::RewardWeighting::kAsPrinted
                                               : learners::RewardWeighting::kRewardWeightedCorr),
        hk_(std::move(hk)),
        designed_(learners::DesignedTripodMatrix(1.0, k.phi)),
        learned_(Eigen::MatrixXd::Zero(m, n)),
        corr_(n, m, k.tau_w),
        reward_corr_(n, m, k.tau_w),
        average_(m, n, k.eps_w),
        w_reward_(m, n),
        gains_(Eigen::MatrixXd::Constant(1, 3, std::numeric_limits<double>::quiet_NaN())),
        restarts_(Eigen::MatrixXd::Zero(1, 4)),
        target_(Eigen::VectorXd::Zero(m)) {
    gains_(0, 0) = learners::ClosedLoopGain(designed_, rho_);
    params_ = {{"gait/designed", &designed_},
               {"gait/learned", &learned_},
               {"gait/reward_learned", &average_.Value()},
               {"gait/gains", &gains_},
               {"gait/restarts", &restarts_}};
    for (const auto& nm : hk_->Parameters()) params_.push_back({"hk/" + nm.name, nm.value});
  }

  void BeginEpisode() override {
    phase_ = phases_[std::min(episode_, phases_.size() - 1)];
    ++episode_;
    // A closed-loop phase takes its matrix as the learning phases left it, and its gain then.
    if (phase_ == Phase::kLearned) {
      corr_.Correlation(learned_);
      gains_(0, 1) = learners::ClosedLoopGain(learned_, rho_learned_);
    } else if (phase_ == Phase::kRewardLearned) {
      gains_(0, 2) = learners::ClosedLoopGain(average_.Value(), rho_learned_);
    }
    have_last_ = false;
    still_ = 0;
    hold_left_ = 0;
    have_prev_y_ = false;
  }

  void Step(const Eigen::VectorXd& x, const Eigen::VectorXd& /*s*/, double r, Eigen::VectorXd& y) override {
    // The learning phases pair x(t) with the command computed from it, y(t); the reward of that
    // step is the one observed after it, so the pair waits one step for it.
    if (hold_left_ > 0) {  // a restart in progress: hold the random targets, learn nothing
      --hold_left_;
      y = target_;
      return;
    }
    switch (phase_) {
      case Phase::kDesigned:
        learners::ClosedLoop(designed_, gains_(0, 0), x, y);
        Watch(y);
        if (!learn_while_moving_ || still_ < moving_steps_) corr_.Update(x, y, 0.0);
        break;
      case Phase::kLearned:
        learners::ClosedLoop(learned_, gains_(0, 1), x, y);
        Watch(y);
        break;
      case Phase::kExplore:
        if (have_last_) Learn(r);
        hk_->Step(x, y);
        last_x_ = x;
        last_y_ = y;
        have_last_ = true;
        break;
      case Phase::kRewardLearned:
        if (guided_) {
          hk_->Step(x, y);
          y.noalias() += gains_(0, 2) * average_.Value() * x;
          y = y.cwiseMax(-1.0).cwiseMin(1.0);
        } else {
          learners::ClosedLoop(average_.Value(), gains_(0, 2), x, y);
        }
        Watch(y);
        break;
    }
    if (restart_steps_ > 0 && still_ >= restart_steps_) Restart(y);
  }

  void EndEpisode(const Eigen::VectorXd& /*s*/, double r) override {
    if (phase_ == Phase::kExplore && have_last_) Learn(r);
    have_last_ = false;
    // The matrix of eq 5.19 as it stands, for the snapshot (the "learned" phase copies it again).
    if (phase_ == Phase::kDesigned) corr_.Correlation(learned_);
  }

  double Value(const Eigen::VectorXd&) const override { return std::numeric_limits<double>::quiet_NaN(); }
  void Policy(const Eigen::VectorXd&, Eigen::VectorXd& y) const override {
    y.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  double LastValue() const override { return std::numeric_limits<double>::quiet_NaN(); }
  double LastTdError() const override { return std::numeric_limits<double>::quiet_NaN(); }
  double LastSigma() const override { return 0.0; }
  std::vector<learners::NamedMatrix> Parameters() const override { return params_; }
  bool Finite() const override { return hk_->Finite() && average_.Value().allFinite() && learned_.allFinite(); }
  void VisitState(learners::StateArchive& a) override {
    // Not visited: phases_, rho_, weighting_ (configuration) and params_ (pointers into the members,
    // which are loaded in place). designed_ never changes after construction; visited anyway.
    a.Tag("agent/gait_matrix");
    hk_->VisitState(a);
    a(designed_);
    a(learned_);
    corr_.VisitState(a);
    reward_corr_.VisitState(a);
    average_.VisitState(a);
    a(w_reward_);
    a(gains_);
    a.Resizable(last_x_);  // empty until the first explore step
    a.Resizable(last_y_);
    a(episode_);
    a(phase_);
    if (a.loading() && (phase_ < Phase::kDesigned || phase_ > Phase::kRewardLearned))
      throw std::runtime_error("gait_matrix agent: loaded phase " + std::to_string(static_cast<int>(phase_)) +
                               " is not one of the four phases");
    a(have_last_);
    a(restarts_);
    a(target_);
    a.Resizable(prev_y_);
    a(still_);
    a(hold_left_);
    a(have_prev_y_);
    a(rng_);
  }

 private:
  static constexpr double kRestartHold = 0.5;   // s: a restart holds its random targets this long
  static constexpr double kRestartRange = 0.5;  // the targets are uniform in ±this
  static constexpr double kMovingWindow = 0.5;  // s: "moving" = the command changed within this window
  static constexpr double kStillTolerance = 0.01;

  /// Counts the RL steps since the command last changed by more than kStillTolerance in an output.
  void Watch(const Eigen::VectorXd& y) {
    if (have_prev_y_ && (y - prev_y_).cwiseAbs().maxCoeff() <= kStillTolerance)
      ++still_;
    else
      still_ = 0;
    prev_y_ = y;
    have_prev_y_ = true;
  }

  /// A latched loop: replace this step's command by random targets and hold them.
  void Restart(Eigen::VectorXd& y) {
    for (Eigen::Index i = 0; i < target_.size(); ++i) target_[i] = rng_.Uniform(-kRestartRange, kRestartRange);
    y = target_;
    hold_left_ = hold_steps_ - 1;
    still_ = 0;
    have_prev_y_ = false;
    restarts_(0, static_cast<Eigen::Index>(phase_)) += 1;
  }

  void Learn(double r) {
    reward_corr_.Update(last_x_, last_y_, r);
    reward_corr_.RewardWeighted(weighting_, w_reward_);
    average_.Update(w_reward_);
  }

  const std::vector<Phase> phases_;
  const double rho_, rho_learned_;
  const long restart_steps_, hold_steps_, moving_steps_;
  const bool learn_while_moving_, guided_;
  Rng& rng_;
  const learners::RewardWeighting weighting_;
  std::unique_ptr<learners::HomeokineticController> hk_;
  Eigen::MatrixXd designed_, learned_;
  learners::CorrelationEstimator corr_, reward_corr_;
  learners::MatrixAverage average_;
  Eigen::MatrixXd w_reward_;
  Eigen::MatrixXd gains_;     // 1 × 3: g of the designed, learned and reward-learned matrices (NaN before use)
  Eigen::MatrixXd restarts_;  // 1 × 4: restarts of a latched loop per phase, counted over the run
  Eigen::VectorXd target_, prev_y_;
  long still_ = 0, hold_left_ = 0;
  bool have_prev_y_ = false;
  Eigen::VectorXd last_x_, last_y_;
  std::vector<learners::NamedMatrix> params_;
  std::size_t episode_ = 0;
  Phase phase_ = Phase::kDesigned;
  bool have_last_ = false;
};

class GaitMatrix final : public ControllerConfigOf<GaitMatrixKeys> {
 public:
  explicit GaitMatrix(GaitMatrixKeys k) : ConfigOf(std::move(k)) {
    const int counts[4] = {params.designed_episodes, params.learned_episodes, params.explore_episodes,
                           params.reward_learned_episodes};
    for (int p = 0; p < 4; ++p)
      phases_.insert(phases_.end(), static_cast<std::size_t>(counts[p]), static_cast<Phase>(p));
  }
  std::unique_ptr<learners::Controller> MakeController(int, int, const ModelConfig*, Rng&) const override {
    throw std::logic_error("controller.kind = \"gait_matrix\" runs only in a learning run (it needs a [task])");
  }
  std::optional<Misfit> CheckRules(const EpisodeRules& rules) const override {
    if (static_cast<int>(phases_.size()) != rules.episodes)
      return Misfit{"controller.designed_episodes",
                    "expected the four phases' episodes (designed, learned, explore, reward_learned) to add up to "
                    "task.episodes = " +
                        std::to_string(rules.episodes) + ", found " + std::to_string(phases_.size())};
    return std::nullopt;
  }
  std::unique_ptr<learners::EpisodicAgent> MakeAgent(int n, int m, const std::vector<StateAxis>&, double dt,
                                                     const ModelConfig* model, Rng& rng) const override {
    if (n != 2 * learners::kHexapodLegs || m != 2 * learners::kHexapodLegs)
      throw KeyError("controller.kind",
                     "expected an agent of 12 joint-angle sensors and 12 servos for \"gait_matrix\" (the hexapod "
                     "with robot.sense_rates = false, or with task.state = \"joints\"), found " +
                         std::to_string(n) + " sensors and " + std::to_string(m) + " motors");
    learners::HomeokineticParams p = params.hk;
    p.n = n;
    p.m = m;
    p.learn_start_steps = std::lround(p.learn_start / dt);  // the homeokinetic part steps once per RL step
    auto hk = std::make_unique<learners::HomeokineticController>(p, model->MakeModel(n, m, rng));
    return std::make_unique<GaitAgent>(params, phases_, std::move(hk), n, m, dt, rng);
  }

 private:
  std::vector<Phase> phases_;
};

}  // namespace

ControllerKind GaitMatrixControllerKind() {
  auto k = MakeKind<ControllerKind, GaitMatrix>("controller", "gait_matrix", [](auto& v, auto& p) { p.Visit(v); });
  k.episodic = true;
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
