// controller.kind = "actor_critic": Doya's continuous-time actor-critic (Doya 2000; thesis Sec
// 5.2), the learner of a learning run (docs/rl.md). It needs a [task]: the task gives its state
// space (one NGnet axis per state dimension) and its RL step.

#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "homeo/kinds/registry.h"
#include "homeo/learners/actor_critic.h"

namespace homeo::engine::kinds {
namespace {

struct ActorCriticKeys {
  double tau = 1.0;
  double kappa = 0.1;
  double critic_rate = 1.0;
  double actor_rate = 5.0;
  double sigma0 = 0.5;
  double v0 = 0.0, v1 = 1.0;
  double noise_tau = 1.0;
  std::string noise = "white";
  int centres = 15;
  double width = 1.0;
  double init_weights = 0.0;

  template <class V>
  void Visit(V& v) {
    v.Real("tau", tau, 0.01, 1000, "s", "discount time constant τ of the value (thesis eq 5.4; 1)");
    v.Real("kappa", kappa, 0.001, 1000, "s",
           "time constant κ of the critic's eligibility trace (eq 5.12; 0.1; κ = Δt is TD(0))");
    v.Real("critic_rate", critic_rate, 0, 1e6, "", "critic learning rate η_V (Doya: 1, unconfirmed; docs/rl.md)");
    v.Real("actor_rate", actor_rate, 0, 1e6, "", "actor learning rate η_A (Doya: 5, unconfirmed; docs/rl.md)");
    v.Real("sigma0", sigma0, 0, 100, "", "exploration scale σ₀ (eq 5.24; 0.5)");
    v.Real("v0", v0, -1000, 1000, "", "σ schedule σ = σ₀·clip((V₁ − V)/(V₁ − V₀), 0, 1): V₀ (Doya 0, the thesis −1)");
    v.Real("v1", v1, -1000, 1000, "", "σ schedule: V₁ (1), must exceed v0");
    v.Real("noise_tau", noise_tau, 0.001, 1000, "s", "time constant τ_n of the exploration noise (eq 5.23; 1)");
    v.Choice("noise", noise, {"white", "per_step"},
             "exploration noise N(t) of eq 5.23: \"white\", continuous white noise of unit intensity (its sd does "
             "not depend on Δt); \"per_step\", N(0,1) drawn afresh each step (docs/rl.md)");
    v.Int("centres", centres, 2, 200, "", "NGnet centres per state axis (15: a 15 × 15 grid over (θ, ω))");
    v.Real("width", width, 0.05, 20, "", "Gaussian width per axis in grid spacings (1)");
    v.Real("init_weights", init_weights, 0, 100, "",
           "critic and actor weights start uniform in ±init_weights (0: zeros, as for Doya's task)");
  }
};

class Agent final : public learners::EpisodicAgent {
 public:
  Agent(const learners::ActorCriticParams& p, learners::Ngnet net, int m, Rng& rng)
      : ac_(p, std::move(net), m, rng), u_(m) {
    Snapshot();
  }
  void BeginEpisode() override { ac_.BeginEpisode(); }
  void Step(const Eigen::VectorXd& /*x*/, const Eigen::VectorXd& s, double r, Eigen::VectorXd& y) override {
    ac_.Step(s, r, y);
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
  double LastSigma() const override { return ac_.LastSigma(); }
  std::vector<learners::NamedMatrix> Parameters() const override {
    return {{"rl/critic_w", &critic_}, {"rl/actor_w", &ac_.ActorWeights()}};
  }
  bool Finite() const override { return ac_.Finite(); }

 private:
  // The critic's weights as a 1 × K matrix for the snapshots, refreshed at every episode end
  // (when the runner takes them).
  void Snapshot() { critic_ = ac_.CriticWeights().transpose(); }
  learners::ActorCritic ac_;
  Eigen::MatrixXd critic_;
  Eigen::VectorXd u_;
};

class ActorCritic final : public ControllerConfigOf<ActorCriticKeys> {
 public:
  explicit ActorCritic(ActorCriticKeys k) : ConfigOf(std::move(k)) {
    if (params.v1 <= params.v0)
      throw std::invalid_argument("controller.v1 must exceed controller.v0, found v0 = " + std::to_string(params.v0) +
                                  ", v1 = " + std::to_string(params.v1));
  }
  std::unique_ptr<learners::Controller> MakeController(int, int, const ModelConfig*, Rng&) const override {
    throw std::logic_error("controller.kind = \"actor_critic\" runs only in a learning run (it needs a [task])");
  }
  std::optional<Misfit> CheckRlStep(double dt) const override {
    // The trace and the noise decay by 1 − Δt/κ and 1 − Δt/τ_n per step: both need Δt ≤ κ, τ_n.
    auto text = [](double v) {
      std::ostringstream o;
      o << v;
      return o.str();
    };
    const std::string expected = "expected at least the task's RL step " + text(dt) + " s, found ";
    if (params.kappa < dt) return Misfit{"controller.kappa", expected + text(params.kappa)};
    if (params.noise_tau < dt) return Misfit{"controller.noise_tau", expected + text(params.noise_tau)};
    return std::nullopt;
  }
  std::unique_ptr<learners::EpisodicAgent> MakeAgent(int /*n*/, int m, const std::vector<StateAxis>& state, double dt,
                                                     const ModelConfig* /*model*/, Rng& rng) const override {
    learners::ActorCriticParams p;
    p.dt = dt;
    p.tau = params.tau;
    p.kappa = params.kappa;
    p.critic_rate = params.critic_rate;
    p.actor_rate = params.actor_rate;
    p.sigma0 = params.sigma0;
    p.v0 = params.v0;
    p.v1 = params.v1;
    p.noise_tau = params.noise_tau;
    p.noise_mode = params.noise == "white" ? learners::NoiseMode::kWhite : learners::NoiseMode::kPerStep;
    p.init_weights = params.init_weights;
    std::vector<learners::NgnetAxis> axes;
    for (const auto& a : state) axes.push_back({params.centres, a.lo, a.hi, a.periodic});
    return std::make_unique<Agent>(p, learners::Ngnet(std::move(axes), params.width), m, rng);
  }
};

}  // namespace

ControllerKind ActorCriticControllerKind() {
  auto k = MakeKind<ControllerKind, ActorCritic>("controller", "actor_critic", [](auto& v, auto& p) { p.Visit(v); });
  k.episodic = true;
  return k;
}

}  // namespace homeo::engine::kinds
