// model.kind = "lwr": locally weighted regression over the last ω samples (thesis Sec 4.2.1.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::LwrModelParams& p) {
  v.Int("window", p.window, 1, 100000, "samples", "ω: the last ω samples are kept and weighted");
  v.Real("sigma", p.sigma, 1e-3, 100, "", "Gaussian kernel width σ in motor space: w = exp(−‖y − y_k‖²/(2σ²))");
  v.Real("ridge", p.ridge, 1e-9, 1e6, "", "ridge λ, towards the prior A = a_init·I, b = 0");
  v.Real("a_init", p.a_init, -10, 10, "", "prior slope (the prediction before any data)");
}

class Lwr final : public ModelConfigOf<learners::LwrModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeLwrModel(params, n, m);
  }
};

}  // namespace

ModelKind LwrModelKind() {
  return MakeKind<ModelKind, Lwr>("model", "lwr", [](auto& v, auto& p) { Visit(v, p); });
}

}  // namespace homeo::engine::kinds
