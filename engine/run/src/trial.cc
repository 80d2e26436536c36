#include "homeo/run/trial.h"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "homeo/analysis/metrics.h"
#include "homeo/core/rng.h"
#include "homeo/run/run_dir.h"
#include "learning_run.h"

namespace homeo::engine {

void SetOutcome(TrialRun& run, std::int64_t steps, const std::optional<std::string>& failure, std::int64_t fail_step) {
  run.steps = steps;
  run.record.steps = steps;
  run.record.failed = failure.has_value() && !run.interrupted;
  if (run.record.failed) {
    run.record.error = *failure;
    run.record.error_step = fail_step;
  }
}

TrialRun RunTrial(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink) {
  if (trial.config.task) return RunLearningRun(trial, opt, sink);
  const auto t0 = std::chrono::steady_clock::now();
  const StudySettings& st = *opt.study;
  const TrialConfig& cfg = trial.config;
  TrialRun run;
  run.record.key = trial.key;
  Rng rng(trial.seed);
  auto world = cfg.robot->MakeWorld(rng);
  const int n = world->SensorCount(), m = world->MotorCount();
  Rng learner_rng(MixSeed(trial.seed, 0x6c6561726e6572ULL));  // "learner": independent of the world's stream
  auto ctrl = cfg.controller->MakeController(n, m, cfg.model.get(), learner_rng);
  const StateLayout layout(world->StateGroups());
  std::vector<std::unique_ptr<MetricGroup>> metrics;
  std::vector<std::string> metric_names = TrialMetricNames();
  for (const auto& def : cfg.robot->Metrics()) {
    metrics.push_back(def.make(layout));
    metric_names.insert(metric_names.end(), def.names.begin(), def.names.end());
  }
  Recorder recorder(trial, st, *world, *ctrl, layout, opt.chunk_rows, opt.record ? sink : nullptr);

  const std::int64_t steps = std::llround(st.duration / robots::kControlPeriod);
  const std::int64_t warmup = std::llround(st.warmup / robots::kControlPeriod);
  Eigen::VectorXd x(n), y(m), xhat_prev(n), state(layout.size());
  xhat_prev.setConstant(std::numeric_limits<double>::quiet_NaN());
  y.setZero();
  std::array<analysis::Mean, kTrialMetricCount> trial_metric;  // indexed by TrialMetric
  const Eigen::MatrixXd* C = nullptr;                          // the controller matrix, for c_diag
  for (const auto& nm : ctrl->Parameters())
    if (nm.name == "controller/C") C = nm.value;
  std::optional<std::string> failure;
  std::int64_t step = 0, fail_step = -1;  // fail_step: index of the control step that failed
  for (; step < steps; ++step) {
    if (opt.abort && (step & 255) == 0 && opt.abort->load(std::memory_order_relaxed)) {
      run.interrupted = true;
      break;
    }
    world->Sense(x);
    if (!x.allFinite()) {
      failure = "sensor values are not finite";
      fail_step = step;
      break;
    }
    ctrl->Step(x, y);
    if (!y.allFinite() || !ctrl->Finite()) {
      failure = "controller state is not finite";
      fail_step = step;
      break;
    }
    if (layout.size() > 0) world->State(state);
    if (step >= warmup) {
      trial_metric[kPredError].Add(ctrl->PredictionError());
      trial_metric[kTimeLoopError].Add(ctrl->TimeLoopError());
      trial_metric[kMeanAbsX].Add(x.cwiseAbs().mean());
      trial_metric[kMeanAbsY].Add(y.cwiseAbs().mean());
      if (C != nullptr) trial_metric[kCDiag].Add(C->diagonal().mean());
      for (auto& mg : metrics) mg->Add(x, state);
    }
    recorder.Record(step, x, y, xhat_prev, state);
    xhat_prev = ctrl->Prediction();
    world->Act(y);
    if (auto fault = world->Check()) {
      failure = fault->reason;
      fail_step = step;
      ++step;  // this step was simulated
      break;
    }
    if (auto end = world->Ended()) {
      run.record.end_reason = *end;  // a result: the metrics cover the steps run so far
      ++step;
      break;
    }
  }
  SetOutcome(run, step, failure, fail_step);
  auto& r = run.record;
  if (run.interrupted) {
    recorder.Abandon();
    return run;
  }
  std::vector<double> values;
  for (const auto& mean : trial_metric) values.push_back(mean.Value());
  for (const auto& mg : metrics) mg->Values(values);
  for (std::size_t i = 0; i < metric_names.size(); ++i)
    r.metrics.emplace_back(metric_names[i],
                           r.failed || i >= values.size() ? std::numeric_limits<double>::quiet_NaN() : values[i]);
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (recorder.active()) {
    r.trajectory = RunDir::TrajectoryName(trial.key);
    recorder.Finish(data::TrialRecord(r));
  }
  return run;
}

}  // namespace homeo::engine
