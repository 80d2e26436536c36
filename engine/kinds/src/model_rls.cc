// model.kind = "rls": recursive least squares with forgetting (thesis Sec 4.2.1.1).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::RlsModelParams& p) {
  v.Real("forgetting", p.forgetting, 1e-3, 1, "", "RLS forgetting factor λ (1: none; < 1 tracks a changing map)");
  v.Real("delta", p.delta, 1e-9, 1e6, "", "initial inverse correlation P_0 = I/δ");
  v.Real("a_init", p.a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
}

class Rls final : public ModelConfigOf<learners::RlsModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeRlsModel(params, n, m);
  }
};

}  // namespace

ModelKind RlsModelKind() {
  return MakeKind<ModelKind, Rls>("model", "rls", [](auto& v, auto& p) { Visit(v, p); });
}

}  // namespace homeo::engine::kinds
