// model.kind = "linear": x̂ = A·y + b (+ S·x), gradient descent on the prediction error (thesis Sec 3.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::LinearModelParams& p) {
  v.Real("eps_a", p.eps_a, 0, 100, "", "model learning rate ε_A (0 freezes A, b and S)");
  v.Real("a_init", p.a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
  v.Real("b_init", p.b_init, -10, 10, "", "initial model bias b_0 = b_init·1");
  v.Bool("extended", p.extended, "extended model x̂ = A·y + b + S·x");
  v.Real("s_init", p.s_init, -10, 10, "", "initial S_0 = s_init·I (n×n), extended model only");
  v.Real("clip", p.clip, 0, 100, "", "each element of ΔA, Δb, ΔS is clipped to ±clip per step (0: off)");
}

class Linear final : public ModelConfigOf<learners::LinearModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeLinearModel(params, n, m);
  }
};

}  // namespace

ModelKind LinearModelKind() {
  return MakeKind<ModelKind, Linear>("model", "linear", [](auto& v, auto& p) { Visit(v, p); });
}

}  // namespace homeo::engine::kinds
