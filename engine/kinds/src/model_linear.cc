// model.kind = "linear": x̂ = A·y + b (+ S·x), gradient descent on the prediction error (thesis Sec 3.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

class Linear final : public ModelConfigOf<learners::LinearModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& /*rng*/) const override {
    return learners::MakeLinearModel(params, n, m);
  }
};

}  // namespace

ModelKind LinearModelKind() {
  return MakeKind<ModelKind, Linear>("model", "linear", [](auto& v, auto& p) { p.Visit(v); });
}

}  // namespace homeo::engine::kinds
