// Micro-benchmark of the workers' share of full-rate recording: EncodeFullChunks (shuffle and
// deflate of one full chunk of every time series, data/src/trajectory_file.cc) on the rows a sphere
// trial records. The rows come from a real closed loop (SphereWorld + homeokinetic controller,
// default parameters, 4096 control steps), laid out as the Recorder lays them out: t, x, y, xhat,
// pose (7 columns) and world/axis_rate (3 columns). Bytes/s counts the raw doubles encoded.

#include <benchmark/benchmark.h>

#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/robots/physics.h"
#include "homeo/robots/sphere.h"

namespace {

using homeo::data::SeriesSpec;
using homeo::data::TrajectoryChunk;

constexpr int kRows = 4096;  // TrialOptions::chunk_rows

struct SphereRows {
  std::vector<SeriesSpec> series;
  TrajectoryChunk chunk;
  std::size_t bytes = 0;
};

const SphereRows& Rows() {
  static const SphereRows rows = [] {
    SphereRows r;
    homeo::robots::PrepareThreadForPhysics();
    homeo::Rng rng(7);
    homeo::robots::SphereWorld world(homeo::robots::SphereParams{}, rng);
    const int n = world.SensorCount(), m = world.MotorCount();
    homeo::learners::HomeokineticParams p;
    p.n = n;
    p.m = m;
    homeo::learners::HomeokineticController ctl(p);
    int state_size = 0;
    for (const auto& g : world.StateGroups()) state_size += static_cast<int>(g.columns.size());
    r.series.push_back({"t", 0, 1, "s", {}, kRows});
    r.series.push_back({"x", 0, n, "", {}, kRows});
    r.series.push_back({"y", 0, m, "", {}, kRows});
    r.series.push_back({"xhat", 0, n, "", {}, kRows});
    for (const auto& g : world.StateGroups())
      r.series.push_back({g.dataset, 0, static_cast<int>(g.columns.size()), "", {}, kRows});
    r.chunk.data.resize(r.series.size());
    Eigen::VectorXd x(n), y(m), s(state_size);
    for (int k = 0; k < kRows; ++k) {
      world.Sense(x);
      const Eigen::VectorXd xhat = ctl.Prediction();
      ctl.Step(x, y);
      world.Act(y);
      world.State(s);
      auto& d = r.chunk.data;
      d[0].push_back(k * homeo::robots::kControlPeriod);
      d[1].insert(d[1].end(), x.data(), x.data() + n);
      d[2].insert(d[2].end(), y.data(), y.data() + m);
      d[3].insert(d[3].end(), xhat.data(), xhat.data() + (xhat.size() == n ? n : 0));
      if (xhat.size() != n) d[3].insert(d[3].end(), static_cast<std::size_t>(n), 0.0);
      std::size_t col = 0;
      for (std::size_t g = 4; g < r.series.size(); ++g)
        for (int c = 0; c < r.series[g].columns; ++c) d[g].push_back(s[static_cast<Eigen::Index>(col++)]);
    }
    for (const auto& d : r.chunk.data) r.bytes += d.size() * sizeof(double);
    return r;
  }();
  return rows;
}

void BM_EncodeSphereChunk(benchmark::State& state) {
  const SphereRows& rows = Rows();
  std::size_t encoded = 0;
  TrajectoryChunk chunk = rows.chunk;
  for (auto _ : state) {
    state.PauseTiming();  // refill the rows into the buffers' kept capacity, as the Recorder does
    for (std::size_t i = 0; i < chunk.data.size(); ++i)
      chunk.data[i].assign(rows.chunk.data[i].begin(), rows.chunk.data[i].end());
    state.ResumeTiming();
    homeo::data::EncodeFullChunks(chunk, rows.series, false);
    benchmark::DoNotOptimize(chunk.encoded.data());
    encoded = 0;
    for (const auto& e : chunk.encoded) encoded += e.bytes.size();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * rows.bytes));
  state.counters["ratio"] = static_cast<double>(encoded) / static_cast<double>(rows.bytes);
}
BENCHMARK(BM_EncodeSphereChunk)->Unit(benchmark::kMicrosecond);

}  // namespace
