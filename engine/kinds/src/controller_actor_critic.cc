// controller.kind = "actor_critic": Doya's continuous-time actor-critic (Doya 2000; thesis Sec
// 5.2), the learner of a learning run (docs/rl.md). It needs a [task]: the task gives its state
// space (one NGnet axis per state dimension) and its RL step.

#include <memory>
#include <optional>
#include <stdexcept>
#include <utility>

#include "actor_critic_keys.h"

namespace homeo::engine::kinds {
namespace {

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
  void VisitState(learners::StateArchive& a) override {
    a.Tag("agent/actor_critic");
    ac_.VisitState(a);
    a(critic_);  // in place: Parameters() points to it
    a(u_);
  }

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
  explicit ActorCritic(ActorCriticKeys k) : ConfigOf(std::move(k)) { params.Check(); }
  std::unique_ptr<learners::Controller> MakeController(int, int, const ModelConfig*, Rng&) const override {
    throw std::logic_error("controller.kind = \"actor_critic\" runs only in a learning run (it needs a [task])");
  }
  std::optional<Misfit> CheckRules(const EpisodeRules& rules) const override { return params.CheckRlStep(rules.Dt()); }
  std::unique_ptr<learners::EpisodicAgent> MakeAgent(int /*n*/, int m, const std::vector<StateAxis>& state, double dt,
                                                     const ModelConfig* /*model*/, Rng& rng) const override {
    auto net = params.Net(state);
    const auto p = params.Params(dt, net.Parts());
    return std::make_unique<Agent>(p, std::move(net), m, rng);
  }
};

}  // namespace

ControllerKind ActorCriticControllerKind() {
  auto k = MakeKind<ControllerKind, ActorCritic>("controller", "actor_critic", [](auto& v, auto& p) { p.Visit(v); });
  k.episodic = true;
  return k;
}

}  // namespace homeo::engine::kinds
