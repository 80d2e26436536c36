#pragma once
// The spec keys of Doya's actor-critic (docs/rl.md), shared by controller.kind = "actor_critic"
// and "hk_actor_critic": the same names, ranges and defaults in both, so a study can compare them
// key for key.

#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "homeo/kinds/registry.h"
#include "homeo/learners/actor_critic.h"

namespace homeo::engine::kinds {

struct ActorCriticKeys {
  double tau = 1.0;
  double kappa = 0.1;
  double critic_rate = 1.0;
  double actor_rate = 5.0;
  double sigma0 = 0.5;
  double v0 = 0.0, v1 = 1.0;
  double noise_tau = 0.0;  // 0: the task's RL step
  std::string noise = "per_step";
  int centres = 15;
  double width = 1.0;
  double init_weights = 0.0;

  template <class V>
  void Visit(V& v) {
    v.Real("tau", tau, 0.01, 1000, "s", "discount time constant τ of the value (thesis eq 5.4; 1)");
    v.Real("kappa", kappa, 0.001, 1000, "s",
           "time constant κ of the critic's eligibility trace (eq 5.12; 0.1; κ = Δt is TD(0))");
    v.Real("critic_rate", critic_rate, 0, 1e6, "",
           "critic learning rate η_V (Doya: 1, unconfirmed; docs/rl.md); with a task state of several parts (the "
           "walk task's per-joint state) each step uses η_V divided by the number of parts");
    v.Real("actor_rate", actor_rate, 0, 1e6, "", "actor learning rate η_A (Doya: 5, unconfirmed; docs/rl.md)");
    v.Real("sigma0", sigma0, 0, 100, "", "exploration scale σ₀ (eq 5.24; 0.5)");
    v.Real("v0", v0, -1000, 1000, "", "σ schedule σ = σ₀·clip((V₁ − V)/(V₁ − V₀), 0, 1): V₀ (Doya 0, the thesis −1)");
    v.Real("v1", v1, -1000, 1000, "", "σ schedule: V₁ (1), must exceed v0");
    v.Real("noise_tau", noise_tau, 0, 1000, "s",
           "time constant τ_n of the exploration noise (eq 5.23); 0, the default: the task's RL step, so that the "
           "default noise is a fresh N(0,1) each step (docs/rl.md \"The noise's correlation time\"); until "
           "2026-12-25 the default was 1 s");
    v.KeyedAt("noise_tau", Value{1.0});
    v.Choice("noise", noise, {"white", "per_step", "unit"},
             "exploration noise N(t) of eq 5.23: \"white\", continuous white noise of unit intensity (its sd does "
             "not depend on Δt); \"per_step\", N(0,1) drawn afresh each step (the default; until 2026-12-25 "
             "\"white\"); \"unit\", the same filter scaled to a stationary sd of 1 at every noise_tau, so that "
             "noise_tau sets only the correlation time (docs/rl.md)");
    v.KeyedAt("noise", Value{std::string("white")});
    v.Int("centres", centres, 2, 200, "", "NGnet centres per state axis (15: a 15 × 15 grid over (θ, ω))");
    v.Real("width", width, 0.05, 20, "", "Gaussian width per axis in grid spacings (1)");
    v.Real("init_weights", init_weights, 0, 100, "",
           "critic and actor weights start uniform in ±init_weights (0: zeros, as for Doya's task)");
  }

  /// Throws KeyError at controller.v1 for v1 ≤ v0 (the ranges cannot say it).
  void Check() const;
  /// The learner's parameters at RL step dt; with a factored network of `parts` parts the critic
  /// rate is divided by `parts` (the activations sum to the number of parts).
  learners::ActorCriticParams Params(double dt, int parts = 1) const;
  /// One NGnet axis per task state axis, `centres` each; a factored network of one part per
  /// group when the axes are in more than one group (StateAxis::group, consecutive axes).
  learners::Ngnet Net(const std::vector<StateAxis>& state) const;
  /// κ and a nonzero τ_n below the RL step (the trace and the noise decay by 1 − Δt/κ, 1 − Δt/τ_n).
  std::optional<ControllerConfig::Misfit> CheckRlStep(double dt) const;
};

inline void ActorCriticKeys::Check() const {
  if (v1 <= v0)
    throw KeyError("controller.v1", "controller.v1 must exceed controller.v0, found v0 = " + std::to_string(v0) +
                                        ", v1 = " + std::to_string(v1));
}

inline learners::ActorCriticParams ActorCriticKeys::Params(double dt, int parts) const {
  learners::ActorCriticParams p;
  p.dt = dt;
  p.tau = tau;
  p.kappa = kappa;
  p.critic_rate = critic_rate / parts;
  p.actor_rate = actor_rate;
  p.sigma0 = sigma0;
  p.v0 = v0;
  p.v1 = v1;
  p.noise_tau = noise_tau > 0 ? noise_tau : dt;
  p.noise_mode = noise == "white"      ? learners::NoiseMode::kWhite
                 : noise == "per_step" ? learners::NoiseMode::kPerStep
                                       : learners::NoiseMode::kUnit;
  p.init_weights = init_weights;
  return p;
}

inline learners::Ngnet ActorCriticKeys::Net(const std::vector<StateAxis>& state) const {
  std::vector<learners::Ngnet> parts;
  std::vector<learners::NgnetAxis> axes;
  for (std::size_t i = 0; i < state.size(); ++i) {
    const auto& a = state[i];
    axes.push_back({centres, a.lo, a.hi, a.periodic});
    if (i + 1 == state.size() || state[i + 1].group != a.group) {
      parts.emplace_back(std::move(axes), width);
      axes.clear();
    }
  }
  if (parts.size() == 1) return std::move(parts[0]);
  return learners::Ngnet::Factored(std::move(parts));
}

inline std::optional<ControllerConfig::Misfit> ActorCriticKeys::CheckRlStep(double dt) const {
  auto text = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  const std::string expected = "expected at least the task's RL step " + text(dt) + " s, found ";
  if (kappa < dt) return ControllerConfig::Misfit{"controller.kappa", expected + text(kappa)};
  if (noise_tau > 0 && noise_tau < dt)
    return ControllerConfig::Misfit{"controller.noise_tau", expected + text(noise_tau)};
  return std::nullopt;
}

}  // namespace homeo::engine::kinds
