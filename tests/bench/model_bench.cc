// Micro-benchmark of HomeokineticController::Step with the LWR forward model (kernel = "motor",
// default parameters, window 2000): the one-pass model against its previous implementation
// (MakeLwrReferenceModel). Each run first fills the window with 2000 warm-up steps on bounded random
// sensor vectors in [-0.8, 0.8], then times Step on further vectors from the same table.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "inputs.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"

namespace {

using homeo::learners::ForwardModel;
using homeo::learners::HomeokineticController;
using homeo::learners::HomeokineticParams;
using homeo::learners::LwrModelParams;

// A controller with a filled window and its input table; kept across the benchmark library's repeated
// calls of one benchmark, so the (for the reference, long) warm-up runs once per case.
struct Warmed {
  std::unique_ptr<HomeokineticController> ctl;
  std::vector<Eigen::VectorXd> inputs;
  std::size_t k = 0;
};

Warmed& WarmedController(int n, bool reference) {
  static std::map<std::pair<int, bool>, Warmed> cache;
  Warmed& w = cache[{n, reference}];
  if (w.ctl) return w;
  HomeokineticParams p;
  p.n = n;
  p.m = n;
  const LwrModelParams lp;  // defaults: window 2000, sigma 0.5, ridge 1e-3
  std::unique_ptr<ForwardModel> model =
      reference ? homeo::learners::MakeLwrReferenceModel(lp, n, n) : homeo::learners::MakeLwrModel(lp, n, n);
  w.ctl = std::make_unique<HomeokineticController>(p, std::move(model));
  w.inputs = homeo_bench::MakeInputs(n, 4096, 23, 0.8);
  Eigen::VectorXd y(n);
  for (int t = 0; t < lp.window; ++t) {  // warm-up: fill the window
    w.ctl->Step(w.inputs[w.k], y);
    w.k = (w.k + 1) & (w.inputs.size() - 1);
  }
  return w;
}

void RunLwrStep(benchmark::State& state, bool reference) {
  const int n = static_cast<int>(state.range(0));
  Warmed& w = WarmedController(n, reference);
  HomeokineticController& ctl = *w.ctl;
  const std::vector<Eigen::VectorXd>& inputs = w.inputs;
  std::size_t& k = w.k;
  Eigen::VectorXd y(n);
  for (auto _ : state) {
    ctl.Step(inputs[k], y);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
    k = (k + 1) & (inputs.size() - 1);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["finite"] = ctl.Finite() ? 1.0 : 0.0;
}

// Arg: n = m.
void BM_LwrStepFast(benchmark::State& state) { RunLwrStep(state, false); }
void BM_LwrStepReference(benchmark::State& state) { RunLwrStep(state, true); }

BENCHMARK(BM_LwrStepFast)->ArgName("n")->Arg(2)->Arg(4)->Arg(12)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LwrStepReference)->ArgName("n")->Arg(2)->Arg(4)->Arg(12)->Unit(benchmark::kMicrosecond);

}  // namespace
