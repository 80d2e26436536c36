// controller.kind = "curiosity": ascent on the learning gain of the forward model (thesis Sec 3.3.3).

#include "homeo/kinds/registry.h"
#include "homeo/learners/curiosity.h"

namespace homeo::engine::kinds {
namespace {

class Curiosity final : public ControllerConfigOf<learners::CuriosityParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                       Rng& rng) const override {
    learners::CuriosityParams p = params;
    p.n = n;
    p.m = m;
    return std::make_unique<learners::CuriosityController>(p, model->MakeModel(n, m, rng));
  }
};

}  // namespace

ControllerKind CuriosityControllerKind() {
  auto k = MakeKind<ControllerKind, Curiosity>("controller", "curiosity", [](auto& v, auto& p) { p.Visit(v); });
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
