#include "homeo/engine/trial.h"

#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include "homeo/analysis/metrics.h"
#include "homeo/core/rng.h"
#include "homeo/engine/schema.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/pendulum.h"
#include "homeo/robots/rover.h"
#include "homeo/robots/sphere.h"
#include "homeo/robots/toy1d.h"

#ifndef HOMEO_VERSION
#define HOMEO_VERSION "0.0.0"
#endif

namespace homeo::engine {
namespace {

const std::string& Str(const ParamSet& p, const std::string& path) {
  return std::get<std::string>(p.at(path));
}

/// The trial's controller and model; their random numbers (an ESN's reservoir, the noise
/// controller's noise) come from `rng`, a stream of the trial's own seed.
std::unique_ptr<learners::ForwardModel> MakeModel(const ParamSet& p, int n, int m, Rng& rng) {
  const std::string& model = Str(p, "model.kind");
  if (model == "linear") return learners::MakeLinearModel(BindHomeokinetic(p, n, m).Linear(), n, m);
  if (model == "rls") return learners::MakeRlsModel(BindRls(p), n, m);
  if (model == "lwr") return learners::MakeLwrModel(BindLwr(p), n, m);
  if (model == "esn") return learners::MakeEsnModel(BindEsn(p), n, m, rng);
  if (model == "rtrl") return learners::MakeRtrlModel(BindRtrl(p), n, m, rng);
  throw SpecError("model.kind \"" + model + "\" has no implementation");
}

std::unique_ptr<learners::Controller> MakeController(const ParamSet& p, int n, int m, Rng& rng) {
  const std::string& kind = Str(p, "controller.kind");
  if (kind == "noise") return std::make_unique<learners::ColouredNoiseController>(BindNoise(p, n, m), rng);
  if (kind == "homeokinetic")
    return std::make_unique<learners::HomeokineticController>(BindHomeokinetic(p, n, m), MakeModel(p, n, m, rng));
  if (kind == "curiosity")
    return std::make_unique<learners::CuriosityController>(BindCuriosity(p, n, m), MakeModel(p, n, m, rng));
  throw SpecError("controller.kind \"" + kind + "\" has no implementation");
}

/// World-specific metrics, fed after warm-up.
class WorldMetrics {
 public:
  virtual ~WorldMetrics() = default;
  virtual void Add(const Eigen::VectorXd& x, const Eigen::VectorXd& state) = 0;
  virtual void Values(std::vector<std::pair<std::string, double>>& out) const = 0;
};

class Toy1dMetrics final : public WorldMetrics {
 public:
  void Add(const Eigen::VectorXd& x, const Eigen::VectorXd&) override { sign_.Add(x[0]); }
  void Values(std::vector<std::pair<std::string, double>>& out) const override {
    out.emplace_back("sign_changes", static_cast<double>(sign_.Value()));
  }

 private:
  analysis::SignChanges sign_;
};

class PendulumMetrics final : public WorldMetrics {
 public:
  explicit PendulumMetrics(double omega_range)
      : grid_(-std::numbers::pi, std::numbers::pi, 20, -omega_range, omega_range, 20) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    grid_.Add(s[0], s[1]);
    turns_.Add(s[0]);
  }
  void Values(std::vector<std::pair<std::string, double>>& out) const override {
    out.emplace_back("full_turns", static_cast<double>(turns_.Value()));
    out.emplace_back("state_coverage", grid_.Fraction());
  }

 private:
  analysis::GridCoverage grid_;
  analysis::FullTurns turns_;
};

/// Thesis Sec 4.5.1, for every robot in the arena: coverage (percent of grid cells visited by
/// the body centre; cell side twice the robot's diameter), path length in the plane, and mean
/// planar speed. State columns 0 and 1 are the body's x and y.
class PlanarMetrics : public WorldMetrics {
 public:
  PlanarMetrics(const robots::TerrainParams& t, double diameter)
      : grid_(-t.arena_size / 2, t.arena_size / 2, robots::CoverageCells(t, diameter), -t.arena_size / 2,
              t.arena_size / 2, robots::CoverageCells(t, diameter)) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    grid_.Add(s[0], s[1]);
    path_.Add(s[0], s[1]);
  }
  void Values(std::vector<std::pair<std::string, double>>& out) const override {
    out.emplace_back("coverage", 100.0 * grid_.Fraction());
    out.emplace_back("path_length", path_.Value());
    const double t = static_cast<double>(std::max<std::int64_t>(path_.Samples() - 1, 1)) * robots::kControlPeriod;
    out.emplace_back("mean_speed", path_.Value() / t);
  }

 private:
  analysis::GridCoverage grid_;
  analysis::PathLength path_;
};

/// Sphere (thesis Sec 3.3): also the mean absolute rotation rate about each mass axis.
class SphereMetrics final : public PlanarMetrics {
 public:
  explicit SphereMetrics(const robots::SphereParams& p)
      : PlanarMetrics(p.terrain, robots::SphereWorld::Diameter(p)) {}
  void Add(const Eigen::VectorXd& x, const Eigen::VectorXd& s) override {
    PlanarMetrics::Add(x, s);
    for (int i = 0; i < 3; ++i) rate_[static_cast<std::size_t>(i)].Add(std::abs(s[7 + i]));
  }
  void Values(std::vector<std::pair<std::string, double>>& out) const override {
    PlanarMetrics::Values(out);
    out.emplace_back("axis1_rate", rate_[0].Value());
    out.emplace_back("axis2_rate", rate_[1].Value());
    out.emplace_back("axis3_rate", rate_[2].Value());
  }

 private:
  std::array<analysis::Mean, 3> rate_;
};

/// Hexapod: also the mean signed speed along the trunk's forward axis (the Ch. 5 reward).
class HexapodMetrics final : public PlanarMetrics {
 public:
  explicit HexapodMetrics(const robots::HexapodParams& p)
      : PlanarMetrics(p.terrain, robots::HexapodWorld::Diameter(p)) {}
  void Add(const Eigen::VectorXd& x, const Eigen::VectorXd& s) override {
    PlanarMetrics::Add(x, s);
    forward_.Add(s[10]);
  }
  void Values(std::vector<std::pair<std::string, double>>& out) const override {
    PlanarMetrics::Values(out);
    out.emplace_back("sagittal_speed", forward_.Value());
  }

 private:
  analysis::Mean forward_;
};

std::unique_ptr<WorldMetrics> MakeMetrics(const ParamSet& p) {
  const std::string& kind = Str(p, "robot.kind");
  if (kind == "toy1d") return std::make_unique<Toy1dMetrics>();
  if (kind == "rover") {
    const auto rp = BindRover(p);
    return std::make_unique<PlanarMetrics>(rp.terrain, robots::RoverWorld::Diameter(rp));
  }
  if (kind == "sphere") return std::make_unique<SphereMetrics>(BindSphere(p));
  if (kind == "hexapod") return std::make_unique<HexapodMetrics>(BindHexapod(p));
  return std::make_unique<PendulumMetrics>(BindPendulum(p).coverage_omega);
}

bool AllFinite(const Eigen::VectorXd& v) { return v.allFinite(); }

}  // namespace

std::unique_ptr<robots::World> MakeWorld(const ParamSet& p, Rng& rng) {
  const std::string& kind = Str(p, "robot.kind");
  if (kind == "toy1d") return std::make_unique<robots::Toy1dWorld>(BindToy1d(p), rng);
  if (kind == "pendulum") return std::make_unique<robots::PendulumWorld>(BindPendulum(p), rng);
  if (kind == "rover") return std::make_unique<robots::RoverWorld>(BindRover(p), rng);
  if (kind == "sphere") return std::make_unique<robots::SphereWorld>(BindSphere(p), rng);
  if (kind == "hexapod") return std::make_unique<robots::HexapodWorld>(BindHexapod(p), rng);
  throw SpecError("robot.kind \"" + kind + "\" has no world");  // unreachable after validation
}

std::optional<CoverageGrid> CoverageGridOf(const ParamSet& p) {
  const std::string& kind = Str(p, "robot.kind");
  auto grid = [](const robots::TerrainParams& t, double diameter) {
    return CoverageGrid{t.arena_size / 2, robots::CoverageCells(t, diameter)};
  };
  if (kind == "rover") {
    const auto rp = BindRover(p);
    return grid(rp.terrain, robots::RoverWorld::Diameter(rp));
  }
  if (kind == "sphere") {
    const auto sp = BindSphere(p);
    return grid(sp.terrain, robots::SphereWorld::Diameter(sp));
  }
  if (kind == "hexapod") {
    const auto hp = BindHexapod(p);
    return grid(hp.terrain, robots::HexapodWorld::Diameter(hp));
  }
  return std::nullopt;
}

std::vector<std::string> MetricNames(const std::string& robot_kind) {
  if (robot_kind == "toy1d") return {"pred_error", "sign_changes"};
  if (robot_kind == "pendulum") return {"pred_error", "full_turns", "state_coverage"};
  if (robot_kind == "rover") return {"pred_error", "coverage", "path_length", "mean_speed"};
  if (robot_kind == "sphere")
    return {"pred_error", "coverage", "path_length", "mean_speed", "axis1_rate", "axis2_rate", "axis3_rate"};
  if (robot_kind == "hexapod") return {"pred_error", "coverage", "path_length", "mean_speed", "sagittal_speed"};
  return {"pred_error"};
}

std::string TrajectoryPath(const std::string& key) { return "trajectories/" + key + ".h5"; }

TrialRun RunTrial(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink) {
  const auto t0 = std::chrono::steady_clock::now();
  const StudySettings& st = *opt.study;
  TrialRun run;
  run.record.key = trial.key;
  Rng rng(trial.seed);
  auto world = MakeWorld(trial.params, rng);
  const int n = world->SensorCount(), m = world->MotorCount();
  Rng learner_rng(MixSeed(trial.seed, 0x6c6561726e6572ULL));  // "learner": independent of the world's stream
  auto ctrl = MakeController(trial.params, n, m, learner_rng);
  auto metrics = MakeMetrics(trial.params);
  const auto groups = world->StateGroups();
  int ns = 0;
  for (const auto& g : groups) ns += static_cast<int>(g.columns.size());

  const std::int64_t steps = std::llround(st.duration / robots::kControlPeriod);
  const std::int64_t warmup = std::llround(st.warmup / robots::kControlPeriod);

  // Trajectory layout: time series first, then snapshot time and parameter snapshots.
  const bool rec = opt.record && sink != nullptr;
  std::vector<data::SeriesSpec> series;
  const int cr = static_cast<int>(opt.chunk_rows);
  series.push_back({"t", 0, 1, "s", {}, cr});
  series.push_back({"x", 0, n, "", world->SensorNames(), cr});
  series.push_back({"y", 0, m, "", world->MotorNames(), cr});
  series.push_back({"xhat", 0, n, "", world->SensorNames(), cr});
  // A one-column group is a 1-D dataset (no column names), wider groups are 2-D.
  for (const auto& g : groups)
    series.push_back({g.dataset, 0, static_cast<int>(g.columns.size()), g.unit,
                      g.columns.size() > 1 ? g.columns : std::vector<std::string>{}, cr});
  const auto signals = ctrl->Signals();
  const std::size_t signal_index = series.size();
  for (const auto& sg : signals) series.push_back({"controller/" + sg.name, 0, 1, "", {}, cr});
  const std::size_t snap_t_index = series.size();
  series.push_back({"snapshot_t", 0, 1, "s", {}});
  const auto params = ctrl->Parameters();
  for (const auto& nm : params)
    series.push_back({nm.name, static_cast<int>(nm.value->rows()), static_cast<int>(nm.value->cols()), "", {}});

  data::TrajectoryChunk chunk;
  chunk.data.resize(series.size());
  auto reserve = [&] {
    for (std::size_t i = 0; i < series.size(); ++i) {
      const std::size_t row = static_cast<std::size_t>(series[i].rows > 0 ? series[i].rows * series[i].columns : series[i].columns);
      chunk.data[i].reserve(row * (i < snap_t_index ? opt.chunk_rows : opt.chunk_rows / 16 + 1));
    }
  };
  std::size_t rows_in_chunk = 0, snaps_in_chunk = 0;
  if (rec) {
    data::TrajectoryAttributes attrs{trial.key, trial.seed, "", ParamsJson(trial.params), HOMEO_VERSION,
                                     HOMEO_MODEL_VERSION};
    attrs.study = st.name;
    sink->Open(trial.key, series, attrs);
    reserve();
  }

  Eigen::VectorXd x(n), y(m), xhat_prev(n), state(ns);
  xhat_prev.setConstant(std::numeric_limits<double>::quiet_NaN());
  y.setZero();
  analysis::Mean pred;
  std::optional<std::string> failure;
  std::int64_t step = 0, fail_step = -1;  // fail_step: index of the control step that failed
  for (; step < steps; ++step) {
    if (opt.abort && (step & 255) == 0 && opt.abort->load(std::memory_order_relaxed)) {
      run.interrupted = true;
      break;
    }
    world->Sense(x);
    if (!AllFinite(x)) {
      failure = "sensor values are not finite";
      fail_step = step;
      break;
    }
    ctrl->Step(x, y);
    if (!AllFinite(y) || !ctrl->Finite()) {
      failure = "controller state is not finite";
      fail_step = step;
      break;
    }
    if (ns > 0) world->State(state);
    if (step >= warmup) {
      pred.Add(ctrl->PredictionError());
      metrics->Add(x, state);
    }
    if (rec) {
      if (step % st.record_every == 0) {
        const double t = static_cast<double>(step) * robots::kControlPeriod;
        chunk.data[0].push_back(t);
        chunk.data[1].insert(chunk.data[1].end(), x.data(), x.data() + n);
        chunk.data[2].insert(chunk.data[2].end(), y.data(), y.data() + m);
        chunk.data[3].insert(chunk.data[3].end(), xhat_prev.data(), xhat_prev.data() + n);
        for (std::size_t g = 0, k = 0; g < groups.size(); ++g)
          for (std::size_t c = 0; c < groups[g].columns.size(); ++c) chunk.data[4 + g].push_back(state[static_cast<Eigen::Index>(k++)]);
        for (std::size_t i = 0; i < signals.size(); ++i) chunk.data[signal_index + i].push_back(*signals[i].value);
        ++rows_in_chunk;
      }
      if (step % st.snapshot_every == 0) {
        ++snaps_in_chunk;
        chunk.data[snap_t_index].push_back(static_cast<double>(step) * robots::kControlPeriod);
        for (std::size_t i = 0; i < params.size(); ++i) {
          const Eigen::MatrixXd& mat = *params[i].value;
          auto& d = chunk.data[snap_t_index + 1 + i];
          for (Eigen::Index r = 0; r < mat.rows(); ++r)
            for (Eigen::Index c = 0; c < mat.cols(); ++c) d.push_back(mat(r, c));  // row-major
        }
      }
      if (rows_in_chunk >= opt.chunk_rows) {
        data::EncodeFullChunks(chunk, series);  // compress here, in parallel, not in the writer
        sink->Chunk(trial.key, std::move(chunk));
        chunk = data::TrajectoryChunk{};
        chunk.data.resize(series.size());
        reserve();
        rows_in_chunk = 0;
        snaps_in_chunk = 0;
      } else if (snaps_in_chunk >= opt.chunk_rows) {
        // Snapshots far more frequent than rows (e.g. record_every ≫ snapshot_every): send them
        // alone so memory stays bounded; the time series keep filling their aligned chunk.
        data::TrajectoryChunk snaps;
        snaps.data.resize(series.size());
        for (std::size_t i = snap_t_index; i < series.size(); ++i) std::swap(snaps.data[i], chunk.data[i]);
        sink->Chunk(trial.key, std::move(snaps));
        snaps_in_chunk = 0;
      }
    }
    xhat_prev = ctrl->Prediction();
    world->Act(y);
    if (auto fault = world->Check()) {
      failure = fault->reason;
      fail_step = step;
      ++step;  // this step was simulated
      break;
    }
  }
  run.steps = step;
  auto& r = run.record;
  r.steps = step;
  if (run.interrupted) {
    if (rec) sink->Abandon(trial.key);
    return run;
  }
  r.failed = failure.has_value();
  if (failure) {
    r.error = *failure;
    r.error_step = fail_step;
  }
  r.metrics.emplace_back("pred_error", pred.Value());
  metrics->Values(r.metrics);
  if (r.failed)
    for (auto& [name, value] : r.metrics) value = std::numeric_limits<double>::quiet_NaN();
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (rec) {
    r.trajectory = TrajectoryPath(trial.key);
    data::EncodeFullChunks(chunk, series);
    sink->Finish(trial.key, std::move(chunk), data::TrialRecord(r));
  }
  return run;
}

}  // namespace homeo::engine
