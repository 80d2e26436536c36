// model.kind = "esn": echo state network with a learned readout (thesis Sec 4.2.2.1).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

class Esn final : public ModelConfigOf<learners::EsnModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& rng) const override {
    return learners::MakeEsnModel(params, n, m, rng);
  }
};

}  // namespace

ModelKind EsnModelKind() {
  return MakeKind<ModelKind, Esn>("model", "esn", [](auto& v, auto& p) { p.Visit(v); });
}

}  // namespace homeo::engine::kinds
