// model.kind = "rls": recursive least squares with forgetting (thesis Sec 4.2.1.1).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

class Rls final : public ModelConfigOf<learners::RlsModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeRlsModel(params, n, m);
  }
};

}  // namespace

ModelKind RlsModelKind() {
  return MakeKind<ModelKind, Rls>("model", "rls", [](auto& v, auto& p) { p.Visit(v); });
}

}  // namespace homeo::engine::kinds
