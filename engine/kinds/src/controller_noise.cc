// controller.kind = "noise": coloured noise as the controller parameters (thesis Sec 4.5, the baseline of Fig 4.10).

#include "homeo/kinds/registry.h"
#include "homeo/learners/noise.h"

namespace homeo::engine::kinds {
namespace {

class Noise final : public ControllerConfigOf<learners::ColouredNoiseParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* /*model*/,
                                                       Rng& rng) const override {
    learners::ColouredNoiseParams p = params;
    p.n = n;
    p.m = m;
    return std::make_unique<learners::ColouredNoiseController>(p, rng);
  }
};

}  // namespace

ControllerKind NoiseControllerKind() {
  auto k = MakeKind<ControllerKind, Noise>("controller", "noise", [](auto& v, auto& p) { p.Visit(v); });
  k.has_model = false;
  return k;
}

}  // namespace homeo::engine::kinds
