// model.kind = "lwr": locally weighted regression over the last ω samples (thesis Sec 4.2.1.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

class Lwr final : public ModelConfigOf<learners::LwrModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeLwrModel(params, n, m);
  }
};

}  // namespace

ModelKind LwrModelKind() {
  return MakeKind<ModelKind, Lwr>("model", "lwr", [](auto& v, auto& p) { p.Visit(v); });
}

}  // namespace homeo::engine::kinds
