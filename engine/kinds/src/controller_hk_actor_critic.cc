// controller.kind = "hk_actor_critic": the actor-critic with a homeokinetic controller inside
// (thesis Ch. 5, docs/rl.md "Homeokinesis inside the actor-critic"). Two modes:
//   "dual"     (Sec 5.5, HK-RL): the homeokinetic command takes the place of the actor's
//              exploration noise, u = s(A(x) + σ(V)·y_HK); both learn every step.
//   "pretrain" (Sec 5.3): for pretrain_time the homeokinetic controller drives the robot while the
//              critic learns its value on-policy and the actor is fitted to its commands; then
//              the actor is propagated through the sign of the value (Fig 5.1) and the ordinary
//              actor-critic (noise exploration) takes over.
// The homeokinetic part sees the robot's sensors (with their noise) and its forward model is the
// trial's [model]; the actor-critic sees the task's state. The homeokinetic controller learns
// from its own commands y_HK (the actor's share of the motor command is, for it, part of the
// environment) and is never reset between episodes.

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "actor_critic_keys.h"
#include "homeo/learners/homeokinetic.h"

namespace homeo::engine::kinds {
namespace {

struct HkActorCriticKeys {
  ActorCriticKeys ac;
  std::string mode = "dual";
  double pretrain_time = 600.0;
  double pretrain_rate = 0.1;
  std::string prop_threshold = "zero";
  std::string pretrain_target = "s_inverse";
  double probe_tau = 0;
  learners::HomeokineticParams hk;

  template <class V>
  void Visit(V& v) {
    v.Choice("mode", mode, {"dual", "pretrain"},
             "\"dual\": HK-RL, the homeokinetic command is the actor's exploration signal, u = s(A(x) + σ(V)·y_HK) "
             "(thesis Sec 5.5); \"pretrain\": homeokinesis drives for pretrain_time while the critic learns and the "
             "actor is fitted to its commands, then the propagated actor-critic takes over (Sec 5.3)");
    ac.Visit(v);
    v.Real("pretrain_time", pretrain_time, 0, 1e7, "s",
           "mode \"pretrain\": simulated time (summed over episodes) before the actor-critic takes over (thesis "
           "Fig 5.2: 10 min)");
    v.Real("pretrain_rate", pretrain_rate, 0, 2, "",
           "mode \"pretrain\": rate ε_H of the actor's fit to the homeokinetic commands per RL step, w^A += "
           "ε_H·(target − A(x))·b(x) (eq 5.18; not given in the thesis: 0.1; stable below 2)");
    v.Choice("prop_threshold", prop_threshold, {"zero", "mean_visited"},
             "mode \"pretrain\": at the switch the actor's weight of each visited basis is kept where the value at "
             "its centre is at least this threshold and negated below it (Fig 5.1): \"zero\", the literal rule for "
             "a signed reward; \"mean_visited\", the mean value over the pre-training states (for a reward ≥ 0, "
             "where V ≥ 0 everywhere)");
    v.Choice("pretrain_target", pretrain_target, {"s_inverse", "y"},
             "mode \"pretrain\": what the actor is fitted to: \"s_inverse\", s⁻¹(y_HK) with |y_HK| clipped to 0.99, "
             "so that the actor's squashed output reproduces the homeokinetic command at the switch; \"y\", y_HK "
             "itself as eq 5.16 prints it");
    v.Real("probe_tau", probe_tau, 0, 1e6, "s",
           "mode \"dual\": the probe is y_HK less its running mean, ȳ ← ȳ + (Δt/probe_tau)·(y_HK − ȳ) from 0, kept "
           "across episodes, so that the actor's rule sees a zero-mean probe (0: y_HK itself, as the thesis; "
           "docs/rl.md)");
    hk.Visit(v);
  }
};

class HkAgent final : public learners::EpisodicAgent {
 public:
  HkAgent(const HkActorCriticKeys& k, learners::ActorCriticParams p, learners::Ngnet net,
          std::unique_ptr<learners::HomeokineticController> hk, int m, Rng& rng)
      : pretrain_(k.mode == "pretrain"),
        inverse_target_(k.pretrain_target == "s_inverse"),
        mean_threshold_(k.prop_threshold == "mean_visited"),
        rate_(k.pretrain_rate),
        switch_steps_(std::llround(k.pretrain_time / p.dt)),
        probe_rate_(k.probe_tau > 0 ? std::min(1.0, p.dt / k.probe_tau) : 0.0),
        hk_(std::move(hk)),
        ac_(p, std::move(net), m, rng),
        y_hk_(Eigen::VectorXd::Zero(m)),
        probe_mean_(Eigen::VectorXd::Zero(m)),
        probe_(Eigen::VectorXd::Zero(m)),
        target_(m),
        visits_(Eigen::VectorXd::Zero(ac_.Net().Size())),
        propagation_(Eigen::MatrixXd::Constant(1, 3, std::numeric_limits<double>::quiet_NaN())) {
    params_ = {{"rl/critic_w", &critic_}, {"rl/actor_w", &ac_.ActorWeights()}};
    if (pretrain_) params_.push_back({"rl/propagation", &propagation_});
    for (const auto& nm : hk_->Parameters()) params_.push_back({"hk/" + nm.name, nm.value});
    Snapshot();
  }

  void BeginEpisode() override { ac_.BeginEpisode(); }

  void Step(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double r, Eigen::VectorXd& y) override {
    if (!pretrain_) {
      hk_->Step(x, y_hk_);
      if (probe_rate_ > 0) {
        probe_mean_ += probe_rate_ * (y_hk_ - probe_mean_);
        probe_ = y_hk_ - probe_mean_;
        ac_.StepWithProbe(s, r, probe_, y);
      } else {
        ac_.StepWithProbe(s, r, y_hk_, y);
      }
    } else if (steps_ < switch_steps_) {
      hk_->Step(x, y_hk_);
      for (Eigen::Index j = 0; j < y_hk_.size(); ++j)
        target_[j] = inverse_target_ ? learners::SquashInverse(std::clamp(y_hk_[j], -0.99, 0.99)) : y_hk_[j];
      ac_.FitStep(s, r, target_, rate_);
      visits_ += ac_.LastBasis();
      y = y_hk_;
    } else {
      if (!switched_) Switch();
      ac_.Step(s, r, y);
    }
    ++steps_;
  }

  void EndEpisode(const Eigen::VectorXd& s, double r) override {
    ac_.EndEpisode(s, r);
    Snapshot();
  }
  double Value(const Eigen::VectorXd& s) const override { return ac_.Value(s); }
  void Policy(const Eigen::VectorXd& s, Eigen::VectorXd& y) const override {
    ac_.Policy(s, y);
    for (Eigen::Index j = 0; j < y.size(); ++j) y[j] = learners::Squash(y[j]);
  }
  double LastValue() const override { return ac_.LastValue(); }
  double LastTdError() const override { return ac_.LastTdError(); }
  double LastSigma() const override { return Exploring() ? 0.0 : ac_.LastSigma(); }
  std::vector<learners::NamedMatrix> Parameters() const override { return params_; }
  bool Finite() const override { return ac_.Finite() && hk_->Finite(); }
  void VisitState(learners::StateArchive& a) override {
    // Not visited: the mode's flags, rate_ and switch_steps_ (configuration) and params_ (pointers into
    // the members, which are loaded in place).
    a.Tag(pretrain_ ? "agent/hk_actor_critic/pretrain" : "agent/hk_actor_critic/dual");
    hk_->VisitState(a);
    ac_.VisitState(a);
    a(y_hk_);
    a(target_);
    a(visits_);
    a(critic_);
    a(propagation_);
    a(steps_);
    a(switched_);
    if (probe_rate_ > 0) {  // only then: a checkpoint of the plain mode keeps its layout
      a(probe_mean_);
      a(probe_);
    }
  }

 private:
  bool Exploring() const { return pretrain_ && !switched_; }
  // The propagation rule at the switch (thesis Sec 5.3, Fig 5.1). A basis counts as visited when its
  // activations over the pre-training steps sum to at least 1 (one step's worth). The mean
  // value over the visited states under the final critic is w·(mean of b(x_t)), as V is linear in b.
  void Switch() {
    switched_ = true;
    const auto steps = static_cast<double>(steps_);
    const double threshold = mean_threshold_ && steps > 0 ? ac_.CriticWeights().dot(visits_) / steps : 0.0;
    std::vector<bool> visited(static_cast<std::size_t>(visits_.size()));
    for (Eigen::Index k = 0; k < visits_.size(); ++k) visited[static_cast<std::size_t>(k)] = visits_[k] >= 1.0;
    Eigen::MatrixXd actor = ac_.ActorWeights();
    const int negated = learners::ActorCritic::PropagateBySign(ac_.CentreValues(), visited, threshold, actor);
    ac_.SetWeights(ac_.CriticWeights(), actor);
    propagation_(0, 0) = steps;
    propagation_(0, 1) = threshold;
    propagation_(0, 2) = negated;
  }
  void Snapshot() { critic_ = ac_.CriticWeights().transpose(); }

  const bool pretrain_, inverse_target_, mean_threshold_;
  const double rate_;
  const long long switch_steps_;
  const double probe_rate_;  // Δt/probe_tau, 0: the probe is y_HK itself
  std::unique_ptr<learners::HomeokineticController> hk_;
  learners::ActorCritic ac_;
  Eigen::VectorXd y_hk_, probe_mean_, probe_, target_, visits_;
  Eigen::MatrixXd critic_;
  Eigen::MatrixXd propagation_;  // 1 × 3: RL steps before the switch, threshold, bases negated (NaN before)
  std::vector<learners::NamedMatrix> params_;
  long long steps_ = 0;
  bool switched_ = false;
};

class HkActorCritic final : public ControllerConfigOf<HkActorCriticKeys> {
 public:
  explicit HkActorCritic(HkActorCriticKeys k) : ConfigOf(std::move(k)) { params.ac.Check(); }
  std::unique_ptr<learners::Controller> MakeController(int, int, const ModelConfig*, Rng&) const override {
    throw std::logic_error("controller.kind = \"hk_actor_critic\" runs only in a learning run (it needs a [task])");
  }
  std::optional<Misfit> CheckRules(const EpisodeRules& rules) const override {
    return params.ac.CheckRlStep(rules.Dt());
  }
  std::unique_ptr<learners::EpisodicAgent> MakeAgent(int n, int m, const std::vector<StateAxis>& state, double dt,
                                                     const ModelConfig* model, Rng& rng) const override {
    learners::HomeokineticParams p = params.hk;
    p.n = n;
    p.m = m;
    p.learn_start_steps = std::lround(p.learn_start / dt);  // the homeokinetic part steps once per RL step
    auto hk = std::make_unique<learners::HomeokineticController>(p, model->MakeModel(n, m, rng));
    auto net = params.ac.Net(state);
    if (params.mode == "pretrain" && net.Parts() > 1)
      throw KeyError("controller.mode",
                     "expected \"dual\" for a task state of several parts (the propagation rule "
                     "of \"pretrain\" needs the value at each basis' centre), found \"pretrain\"");
    const auto ac = params.ac.Params(dt, net.Parts());
    return std::make_unique<HkAgent>(params, ac, std::move(net), std::move(hk), m, rng);
  }
};

}  // namespace

ControllerKind HkActorCriticControllerKind() {
  auto k =
      MakeKind<ControllerKind, HkActorCritic>("controller", "hk_actor_critic", [](auto& v, auto& p) { p.Visit(v); });
  k.episodic = true;
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
