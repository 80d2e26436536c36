// model.kind = "rtrl": fully connected recurrent net learned by real-time recurrent learning (thesis Sec 4.2.2.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

class Rtrl final : public ModelConfigOf<learners::RtrlModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& rng) const override {
    return learners::MakeRtrlModel(params, n, m, rng);
  }
};

}  // namespace

ModelKind RtrlModelKind() {
  return MakeKind<ModelKind, Rtrl>("model", "rtrl", [](auto& v, auto& p) { p.Visit(v); });
}

}  // namespace homeo::engine::kinds
