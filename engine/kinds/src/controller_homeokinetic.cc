// controller.kind = "homeokinetic": homeokinesis, y = tanh(C·x + h), C and h descend the time-loop error (thesis Ch. 3;
// corrected rules in docs/equations.md).

#include <cmath>

#include "homeo/kinds/registry.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/robots/world.h"

namespace homeo::engine::kinds {
namespace {

class Homeokinetic final : public ControllerConfigOf<learners::HomeokineticParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::Controller> MakeController(int n, int m, const ModelConfig* model,
                                                       Rng& rng) const override {
    learners::HomeokineticParams p = params;
    p.n = n;
    p.m = m;
    p.learn_start_steps = std::lround(p.learn_start / robots::kControlPeriod);
    return std::make_unique<learners::HomeokineticController>(p, model->MakeModel(n, m, rng));
  }
};

}  // namespace

ControllerKind HomeokineticControllerKind() {
  auto k = MakeKind<ControllerKind, Homeokinetic>("controller", "homeokinetic", [](auto& v, auto& p) { p.Visit(v); });
  k.has_model = true;
  return k;
}

}  // namespace homeo::engine::kinds
