// model.kind = "rtrl": fully connected recurrent net learned by real-time recurrent learning (thesis Sec 4.2.2.2).

#include "homeo/kinds/registry.h"
#include "homeo/learners/model.h"

namespace homeo::engine::kinds {
namespace {

template <class V>
void Visit(V& v, learners::RtrlModelParams& p) {
  v.Int("units", p.units, 1, 200, "", "hidden units q (cost per step grows as q⁴)");
  v.Real("eps_a", p.eps_a, 0, 100, "", "learning rate of every weight (RTRL for the recurrent ones)");
  v.Real("init_scale", p.init_scale, 0, 10, "",
         "initial input weights uniform in ±init_scale, recurrent weights in ±init_scale/√q");
  v.Real("a_init", p.a_init, -10, 10, "", "initial direct motor-to-output weights W^yo = a_init·I");
  v.Real("clip", p.clip, 0, 100, "", "each element of a weight update is clipped to ±clip per step (0: off)");
}

class Rtrl final : public ModelConfigOf<learners::RtrlModelParams> {
 public:
  using ConfigOf::ConfigOf;
  std::unique_ptr<learners::ForwardModel> MakeModel(int n, int m, Rng& rng) const override {
    return learners::MakeRtrlModel(params, n, m, rng);
  }
};

}  // namespace

ModelKind RtrlModelKind() {
  return MakeKind<ModelKind, Rtrl>("model", "rtrl", [](auto& v, auto& p) { Visit(v, p); });
}

}  // namespace homeo::engine::kinds
