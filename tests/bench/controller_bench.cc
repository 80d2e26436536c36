// Micro-benchmark of HomeokineticController::Step (controller + model update + output).
// Sensor inputs come from a precomputed table of bounded random vectors, so the timed loop
// contains only the Step call.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "inputs.h"
#include "homeo/learners/homeokinetic.h"

namespace {

using homeo::learners::HomeokineticController;
using homeo::learners::HomeokineticParams;

// Arg 0: n = m (1, 4, 12); arg 1: extended model (0/1).
void BM_HomeokineticStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  HomeokineticParams p;
  p.n = n;
  p.m = n;
  p.extended = state.range(1) != 0;
  HomeokineticController ctl(p);
  const std::vector<Eigen::VectorXd> inputs = homeo_bench::MakeInputs(n, 4096, 17, 1.0);
  Eigen::VectorXd y(n);
  std::size_t k = 0;
  for (auto _ : state) {
    ctl.Step(inputs[k], y);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
    k = (k + 1) & (inputs.size() - 1);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["finite"] = ctl.Finite() ? 1.0 : 0.0;
}

BENCHMARK(BM_HomeokineticStep)
    ->ArgNames({"n", "ext"})
    ->Args({1, 0})
    ->Args({4, 0})
    ->Args({12, 0})
    ->Args({1, 1})
    ->Args({4, 1})
    ->Args({12, 1});

}  // namespace
