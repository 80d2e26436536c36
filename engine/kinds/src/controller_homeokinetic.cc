// controller.kind = "homeokinetic": homeokinesis, y = tanh(C·x + h), C and h descend the time-loop error (thesis Ch. 3;
// corrected rules in docs/equations.md).

#include "homeo/kinds/registry.h"
#include "homeo/learners/homeokinetic.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::HomeokineticParams& p) {
  v.Real("eps_c", p.eps_c, 0, 100, "", "controller learning rate ε_C (0 freezes C and h)");
  v.Bool("learn_bias", p.learn_bias, "learn the controller bias h");
  v.Real("c_init", p.c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
  v.Real("h_init", p.h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
  v.Real("pinv_lambda", p.pinv_lambda, 0, 1, "", "λ added to L·Lᵀ in the pseudo-inverse L⁺ = Lᵀ(L·Lᵀ + λI)⁻¹");
  v.Real("clip", p.clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
  v.Bool("log_error", p.log_error, "logarithmic error: scale the controller update by 0.1/(ηᵀη + 0.001)");
}

class Homeokinetic final : public ControllerConfigOf<learners::HomeokineticParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                       Rng& rng) const override {
    learners::HomeokineticParams p = params;
    p.n = n;
    p.m = m;
    return std::make_unique<learners::HomeokineticController>(p, model->MakeModel(n, m, rng));
  }
};

}  // namespace

ControllerKind HomeokineticControllerKind() {
  auto k = MakeKind<ControllerKind, Homeokinetic>("controller", "homeokinetic", [](auto& v, auto& p) { Visit(v, p); });
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
