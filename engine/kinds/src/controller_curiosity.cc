// controller.kind = "curiosity": ascent on the learning gain of the forward model (thesis Sec 3.3.3).

#include "homeo/kinds/registry.h"
#include "homeo/learners/curiosity.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::CuriosityParams& p) {
  v.Real("eps_c", p.eps_c, 0, 100, "", "controller learning rate ε_C (ascent on the learning gain)");
  v.Int("theta", p.theta, 1, 100000, "steps", "θ: the learning gain compares ⟨E⟩ now with ⟨E⟩ θ steps ago");
  v.Real("tau", p.tau, 1, 1e6, "steps", "τ: time constant of the sliding average ⟨E⟩ of the prediction error");
  v.Bool("explore", p.explore, "exploratory factor: scale the update by f = 1/(|D| + δ)");
  v.Real("delta", p.delta, 1e-9, 1e3, "", "δ in the exploratory factor");
  v.Real("c_init", p.c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
  v.Real("h_init", p.h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
  v.Real("clip", p.clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
}

class Curiosity final : public ControllerConfigOf<learners::CuriosityParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                       Rng& rng) const override {
    learners::CuriosityParams p = params;
    p.n = n;
    p.m = m;
    return std::make_unique<learners::CuriosityController>(p, model->MakeModel(n, m, rng));
  }
};

}  // namespace

ControllerKind CuriosityControllerKind() {
  auto k = MakeKind<ControllerKind, Curiosity>("controller", "curiosity", [](auto& v, auto& p) { Visit(v, p); });
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
