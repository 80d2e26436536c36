// model.kind = "esn": echo state network with a learned readout (thesis Sec 4.2.2.1).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::EsnModelParams& p) {
  v.Int("units", p.units, 1, 2000, "", "reservoir size p");
  v.Real("connectivity", p.connectivity, 1e-3, 1, "", "fraction of non-zero reservoir weights W^ss");
  v.Real("spectral_radius", p.spectral_radius, 0, 2, "", "W^ss is scaled to this spectral radius (< 1: echo states)");
  v.Real("input_scaling", p.input_scaling, 0, 10, "", "input weights W^xs, W^ys uniform in ±input_scaling");
  v.Real("eps_a", p.eps_a, 0, 100, "", "learning rate of the output weights W^xo, W^yo, W^so and bias b");
  v.Real("a_init", p.a_init, -10, 10, "", "initial W^yo = a_init·I; W^xo, W^so, b start at 0");
  v.Real("clip", p.clip, 0, 100, "", "each element of an output-weight update is clipped to ±clip per step (0: off)");
  v.Bool("rls_readout", p.rls_readout,
         "learn the output weights by RLS instead of gradient descent (eps_a, clip unused)");
  v.Real("forgetting", p.forgetting, 1e-3, 1, "", "RLS readout: forgetting factor λ");
  v.Real("delta", p.delta, 1e-9, 1e6, "", "RLS readout: P_0 = I/δ");
}

class Esn final : public ModelConfigOf<learners::EsnModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& rng) const override {
    return learners::MakeEsnModel(params, n, m, rng);
  }
};

}  // namespace

ModelKind EsnModelKind() {
  return MakeKind<ModelKind, Esn>("model", "esn", [](auto& v, auto& p) { Visit(v, p); });
}

}  // namespace homeo::engine::kinds
