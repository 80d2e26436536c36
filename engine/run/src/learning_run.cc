// A learning run (docs/rl.md "Tasks and episodes"): one trial of an episodic controller is many
// episodes of its task. Each episode starts a new world from the task's start rule; the agent
// keeps what it learned. Per RL step: the agent acts on (sensors, task state, reward), the
// command is held for the task's control periods, then the task observes the new state. A
// failure (the task's rule) gives the penalty reward for the penalty steps, then the episode
// ends. Per episode: return, t_up, failed, steps, stored in the episodes table; per trial the
// learning metrics. A learning run checkpoints its whole state at episode boundaries (at most
// every TrialOptions::checkpoint_every seconds, and when the run is asked to stop) and resumes
// from its last checkpoint bit-identically (docs/storage.md "Checkpoints").

#include "learning_run.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <limits>
#include <optional>

#include "homeo/core/build_info.h"
#include "homeo/core/rng.h"
#include "homeo/learners/state.h"
#include "homeo/run/run_dir.h"

namespace homeo::engine {
namespace {

/// The trajectory of a learning run: rows of the recorded episodes (episode 0, every k-th, the
/// last), and at each recorded episode's end a snapshot of the agent's weights and of its value
/// and policy maps over the task's state grid (2-D states; the first motor's policy).
class LearningRecorder {
 public:
  LearningRecorder(const Trial& trial, const StudySettings& study, const robots::World& world,
                   const learners::EpisodicAgent& agent, const std::vector<StateAxis>& axes, int map_points,
                   std::size_t chunk_rows, TrajectorySink* sink, const std::string* resume_copy)
      : key_(trial.key), sink_(sink), chunk_rows_(chunk_rows), axes_(axes), points_(map_points) {
    if (!sink_) return;
    const int cr = static_cast<int>(chunk_rows);
    std::vector<std::string> names;
    for (const auto& a : axes) names.push_back(a.name);
    series_ = {{"t", 0, 1, "s", {}, cr},
               {"episode", 0, 1, "", {}, cr},
               {"rl/state", 0, static_cast<int>(axes.size()), "", names, cr},
               {"x", 0, world.SensorCount(), "", world.SensorNames(), cr},
               {"y", 0, world.MotorCount(), "", world.MotorNames(), cr},
               {"rl/reward", 0, 1, "", {}, cr},
               {"rl/value", 0, 1, "", {}, cr},
               {"rl/td_error", 0, 1, "", {}, cr},
               {"rl/sigma", 0, 1, "", {}, cr}};
    // The world's state (pose, velocities, …) with every row, as a trial records it: a one-column
    // group is a 1-D dataset, wider groups are 2-D.
    state_series_ = series_.size();
    for (const auto& g : world.StateGroups())
      series_.push_back({g.dataset, 0, static_cast<int>(g.columns.size()), g.unit,
                         g.columns.size() > 1 ? g.columns : std::vector<std::string>{}, cr});
    rows_series_ = series_.size();
    series_.push_back({"snapshot_t", 0, 1, "s", {}});
    series_.push_back({"snapshot_episode", 0, 1, "", {}});
    params_ = agent.Parameters();
    for (const auto& nm : params_)
      series_.push_back({nm.name, static_cast<int>(nm.value->rows()), static_cast<int>(nm.value->cols()), "", {}});
    maps_ = axes.size() == 2;
    if (maps_) {
      // Map rows follow the second axis (ω), columns the first (θ): map(i, j) at
      // (θ_j, ω_i), both over their axis' [lo, hi] in `points` steps.
      series_.push_back({"rl/value_map", points_, points_, "", {}});
      series_.push_back({"rl/policy_map", points_, points_, "", {}});
      series_.push_back({"rl/map_axis0", 1, points_, "", {}});  // the θ of the map's columns
      series_.push_back({"rl/map_axis1", 1, points_, "", {}});  // the ω of its rows
    }
    data::TrajectoryAttributes attrs{trial.key,        trial.seed,           study.name, ParamsJson(trial.params),
                                     homeo::Version(), homeo::ModelVersion()};
    chunk_.data.resize(series_.size());
    if (resume_copy)
      sink_->Resume(key_, series_, *resume_copy);  // the file as the checkpoint left it
    else
      sink_->Open(key_, series_, attrs);
  }
  bool active() const { return sink_ != nullptr; }
  TrajectorySink* sink() const { return sink_; }

  /// The rows and snapshots not yet sent (a checkpoint keeps them: the file has only what was sent).
  void VisitState(learners::StateArchive& a) {
    a.Tag("learning-recorder");
    std::uint64_t rows = rows_, series = chunk_.data.size();
    a(rows);
    a(series);
    if (series != chunk_.data.size()) throw std::runtime_error("the checkpoint records another set of series");
    rows_ = rows;
    for (auto& d : chunk_.data) {
      std::uint64_t n = d.size();
      a(n);
      if (a.loading()) d.resize(n);
      a(d);
    }
  }

  void Row(double t, std::int64_t episode, const Eigen::VectorXd& s, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
           double r, const Eigen::VectorXd& state, const learners::EpisodicAgent& agent) {
    if (!sink_) return;
    auto& d = chunk_.data;
    d[0].push_back(t);
    d[1].push_back(static_cast<double>(episode));
    d[2].insert(d[2].end(), s.data(), s.data() + s.size());
    d[3].insert(d[3].end(), x.data(), x.data() + x.size());
    d[4].insert(d[4].end(), y.data(), y.data() + y.size());
    d[5].push_back(r);
    d[6].push_back(agent.LastValue());
    d[7].push_back(agent.LastTdError());
    d[8].push_back(agent.LastSigma());
    Eigen::Index col = 0;
    for (std::size_t i = state_series_; i < rows_series_; ++i) {
      const auto w = static_cast<Eigen::Index>(series_[i].columns);
      d[i].insert(d[i].end(), state.data() + col, state.data() + col + w);
      col += w;
    }
    if (++rows_ >= chunk_rows_) Flush();
  }

  void Snapshot(double t, std::int64_t episode, const learners::EpisodicAgent& agent) {
    if (!sink_) return;
    auto& d = chunk_.data;
    std::size_t i = rows_series_;
    d[i++].push_back(t);
    d[i++].push_back(static_cast<double>(episode));
    for (const auto& nm : params_) {
      const Eigen::MatrixXd& mat = *nm.value;
      for (Eigen::Index r = 0; r < mat.rows(); ++r)
        for (Eigen::Index c = 0; c < mat.cols(); ++c) d[i].push_back(mat(r, c));  // row-major
      ++i;
    }
    if (maps_) {
      Eigen::VectorXd s(2);
      auto at = [&](const StateAxis& a, int k) { return a.lo + (a.hi - a.lo) * k / (points_ - 1); };
      for (int r = 0; r < points_; ++r)
        for (int c = 0; c < points_; ++c) {
          s << at(axes_[0], c), at(axes_[1], r);
          d[i].push_back(agent.Value(s));
          agent.Policy(s, policy_);
          d[i + 1].push_back(policy_.size() > 0 ? policy_[0] : std::numeric_limits<double>::quiet_NaN());
        }
      for (int c = 0; c < points_; ++c) d[i + 2].push_back(at(axes_[0], c));
      for (int r = 0; r < points_; ++r) d[i + 3].push_back(at(axes_[1], r));
    }
  }

  void Finish(data::TrialRecord&& record) {
    if (!sink_) return;
    sink_->Finish(key_, std::move(chunk_), std::move(record));
    sink_ = nullptr;
  }
  void Abandon() {
    if (!sink_) return;
    sink_->Abandon(key_);
    sink_ = nullptr;
  }
  void SetMotors(int m) { policy_.resize(m); }

 private:
  void Flush() {
    // Full chunks are encoded here, on the worker, as a trial's are (Recorder::Record). The last,
    // partial chunk of a run whose length is not known in advance is left to the writer's filters:
    // encoded here it would be padded to a full chunk whose padding is stored, not compressed.
    data::EncodeFullChunks(chunk_, series_, false);
    sink_->Chunk(key_, data::TakeForSending(chunk_));
    rows_ = 0;
  }
  std::string key_;
  TrajectorySink* sink_;
  std::size_t chunk_rows_;
  std::vector<StateAxis> axes_;
  int points_;
  bool maps_ = false;
  std::vector<data::SeriesSpec> series_;
  std::vector<learners::NamedMatrix> params_;
  std::size_t state_series_ = 0, rows_series_ = 0, rows_ = 0;
  data::TrajectoryChunk chunk_;
  Eigen::VectorXd policy_;
};

/// Where a learning run stands between two episodes, beside its agent, task and random streams.
struct Progress {
  std::int64_t next_episode = 0, control_steps = 0, checkpoints = 0;
  double t_run = 0;  ///< simulated time over the whole run (s)
  std::int64_t successes = 0, criterion_at = -1, failures = 0;
  double sum_t_up = 0, sum_return = 0;
  double wall_before = 0;  ///< wall seconds of the earlier sessions of this run
  std::vector<data::EpisodeRecord> episodes;

  void VisitState(learners::StateArchive& a) {
    a.Tag("learning-run");
    a(next_episode), a(control_steps), a(checkpoints), a(t_run);
    a(successes), a(criterion_at), a(failures), a(sum_t_up), a(sum_return), a(wall_before);
    std::uint64_t n = episodes.size();
    a(n);
    if (a.loading()) episodes.resize(n);
    for (auto& e : episodes) a(e.episode), a(e.ret), a(e.t_up), a(e.failed), a(e.steps);
  }
};

/// The first line of a checkpoint file, readable without the learners (publishing a stage copies
/// the pair; tests and `homeo status` read the episode): "homeo-checkpoint 1 copy=NAME episode=E",
/// NAME the trajectory's copy ("-": none), E the episode the run goes on with.
constexpr const char* kCheckpointMagic = "homeo-checkpoint 1 copy=";

/// Everything a learning run carries from one episode to the next, visited in one order both ways.
void VisitRun(learners::StateArchive& a, const Trial& trial, Progress& p, Rng& world_rng, Rng& learner_rng,
              Rng& task_rng, learners::EpisodicAgent& agent, Task& task, LearningRecorder& recorder) {
  a.Tag(trial.key);
  a.Tag(homeo::ModelVersion());
  p.VisitState(a);
  a(world_rng), a(learner_rng), a(task_rng);
  agent.VisitState(a);
  task.VisitState(a);
  recorder.VisitState(a);
}

}  // namespace

std::optional<std::string> CheckpointCopyOf(const std::string& text) {
  const std::string magic = kCheckpointMagic;
  const auto nl = text.find('\n');
  if (text.compare(0, magic.size(), magic) != 0 || nl == std::string::npos) return std::nullopt;
  const auto space = text.find(' ', magic.size());
  if (space == std::string::npos || space > nl) return std::nullopt;
  const std::string copy = text.substr(magic.size(), space - magic.size());
  return copy == "-" ? std::string() : copy;
}

std::optional<CheckpointHeader> ReadCheckpointHeader(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string first;
  std::getline(in, first);
  const auto copy = CheckpointCopyOf(first + "\n");
  const auto at = first.find(" episode=");
  if (!copy || at == std::string::npos) return std::nullopt;
  return CheckpointHeader{*copy, std::strtoll(first.c_str() + at + 9, nullptr, 10)};
}

TrialRun RunLearningRun(const Trial& trial, const TrialOptions& opt, TrajectorySink* sink) {
  const auto t0 = std::chrono::steady_clock::now();
  const StudySettings& st = *opt.study;
  const TrialConfig& cfg = trial.config;
  TrialRun run;
  run.record.key = trial.key;
  // Three streams, all from the trial's seed: the world's (sensor noise), the learner's
  // (exploration, initial weights) and the task's (episode starts).
  Rng rng(trial.seed);
  Rng learner_rng(MixSeed(trial.seed, 0x6c6561726e6572ULL));  // "learner"
  Rng task_rng(MixSeed(trial.seed, 0x7461736bULL));           // "task"
  const EpisodeRules rules = cfg.task->Rules();
  const std::vector<StateAxis> axes = cfg.task->State();
  const double dt = rules.Dt();

  auto world = [&] {
    Rng scratch(0);  // a world only for its shape (draws nothing from the trial's streams)
    return cfg.robot->MakeWorld(scratch);
  }();
  const int n = world->SensorCount(), m = world->MotorCount();
  const StateLayout layout(world->StateGroups());
  auto task = cfg.task->MakeTask(*cfg.robot, layout);
  // The agent's body: the robot's, or the reduced one the task maps onto it (a virtual leg).
  const int an = task->AgentSensors(n), am = task->AgentMotors(m);
  auto agent = cfg.controller->MakeAgent(an, am, axes, dt, cfg.model.get(), learner_rng);
  TrajectorySink* out = opt.record ? sink : nullptr;

  // A checkpoint of this trial, when the sink keeps them: the run goes on from it.
  const bool checkpointing = sink && sink->KeepsCheckpoints() && !opt.checkpoints.empty();
  const std::filesystem::path state_file = opt.checkpoints / (trial.key + kCheckpointSuffix);
  std::optional<std::string> saved, saved_copy;
  // A checkpoint that cannot be used fails its trial, and the writer removes it with the record.
  const auto unusable = [&](const std::string& why) {
    return std::runtime_error("checkpoint " + state_file.string() + " " + why +
                              "; the trial is recorded as failed and the checkpoint removed: --retry-failed runs it "
                              "from its first episode");
  };
  if (checkpointing && std::filesystem::exists(state_file)) {
    std::ifstream in(state_file, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    saved = text.str();
    saved_copy = CheckpointCopyOf(*saved);
    if (!in || !saved_copy) throw unusable("is not a homeo checkpoint");
    if (!saved_copy->empty() && !std::filesystem::exists(opt.checkpoints / *saved_copy))
      throw unusable("names the trajectory copy " + *saved_copy + ", which is missing");
    if (saved_copy->empty() != (out == nullptr))
      throw unusable(std::string("was made by a run that ") + (out ? "did not record" : "recorded") +
                     " the trajectory");
  }
  LearningRecorder recorder(trial, st, *world, *agent, axes, rules.map_points, opt.chunk_rows, out,
                            saved && !saved_copy->empty() ? &*saved_copy : nullptr);
  recorder.SetMotors(am);
  world.reset();

  Progress p;
  if (saved) {
    try {
      auto a = learners::StateArchive::Loader(saved->substr(saved->find('\n') + 1));
      VisitRun(a, trial, p, rng, learner_rng, task_rng, *agent, *task, recorder);
      a.Done();
    } catch (const std::runtime_error& e) {
      recorder.Abandon();
      throw unusable("does not fit this trial (" + std::string(e.what()) + ")");
    }
  }
  // Checkpoints at episode boundaries: at most every checkpoint_every seconds, and when the run
  // is asked to stop (then the run stops there; nothing since the last one is redone on resume).
  auto last_checkpoint = std::chrono::steady_clock::now();
  const double wall_at_start = p.wall_before;
  auto checkpoint = [&] {
    ++p.checkpoints;
    p.wall_before = wall_at_start + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto a = learners::StateArchive::Saver();
    VisitRun(a, trial, p, rng, learner_rng, task_rng, *agent, *task, recorder);
    const std::string copy = out ? trial.key + "." + std::to_string(p.checkpoints) + ".h5" : std::string();
    sink->Checkpoint(trial.key,
                     std::string(kCheckpointMagic) + (copy.empty() ? "-" : copy) +
                         " episode=" + std::to_string(p.next_episode) + "\n" + a.Blob(),
                     copy);
    last_checkpoint = std::chrono::steady_clock::now();
  };

  Eigen::VectorXd x(n), y(m), s(static_cast<Eigen::Index>(axes.size())), state(layout.size()), ax(an), ay(am);
  y.setZero();
  ay.setZero();
  std::optional<std::string> failure;
  std::int64_t fail_step = -1, since_checkpoint = 0;
  auto& episodes = run.record.episodes;
  episodes = std::move(p.episodes);  // those of the run so far, when resumed
  episodes.reserve(static_cast<std::size_t>(rules.episodes));
  for (auto ep = static_cast<int>(p.next_episode); ep < rules.episodes && !failure; ++ep) {
    const bool abort = opt.abort && opt.abort->load(std::memory_order_relaxed);
    const bool stopping = checkpointing && opt.stop && opt.stop->load(std::memory_order_relaxed);
    if (abort || stopping) {
      if (checkpointing && since_checkpoint > 0) {
        p.next_episode = ep;
        p.episodes = episodes;
        checkpoint();
      }
      run.interrupted = true;
      break;
    }
    if (checkpointing && since_checkpoint > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count() >=
            opt.checkpoint_every) {
      p.next_episode = ep;
      p.episodes = episodes;
      checkpoint();
      since_checkpoint = 0;
    }
    ++since_checkpoint;
    world = task->StartEpisode(rng, task_rng);
    agent->BeginEpisode();
    const bool record =
        recorder.active() && rules.record_every > 0 && (ep % rules.record_every == 0 || ep == rules.episodes - 1);
    double r = 0, ret = 0;
    world->Sense(x);
    world->State(state);
    task->Observe(state, x, s, r);
    std::int64_t k = 0, penalty = -1;  // penalty: steps since the failure, −1 before one
    for (;; ++k) {
      if (k >= rules.steps || penalty >= rules.penalty_steps) {
        agent->EndEpisode(s, r);
        break;
      }
      if (!x.allFinite()) {
        failure = "sensor values are not finite";
        break;
      }
      task->MapSensors(x, ax);
      agent->Step(ax, s, r, ay);
      task->MapMotors(ay, y);
      if (!y.allFinite() || !agent->Finite()) {
        failure = "controller state is not finite";
        break;
      }
      if (record) recorder.Row(p.t_run, ep, s, x, y, r, state, *agent);
      for (int c = 0; c < rules.control_steps; ++c) {
        world->Act(y);
        ++p.control_steps;
        if (auto fault = world->Check()) {
          failure = fault->reason;
          break;
        }
      }
      if (failure) break;
      p.t_run += dt;
      world->Sense(x);
      world->State(state);
      task->Observe(state, x, s, r);
      if (penalty < 0 && task->Failed()) penalty = 0;
      if (penalty >= 0) {
        r = rules.penalty_reward;
        ++penalty;
      }
      ret += r * dt;
    }
    if (failure) {
      fail_step = p.control_steps;
      break;
    }
    data::EpisodeRecord e;
    e.episode = ep;
    e.ret = ret;
    e.t_up = task->GoalTime();
    e.failed = task->Failed();
    e.steps = k;
    episodes.push_back(e);
    p.failures += e.failed ? 1 : 0;
    p.sum_t_up += e.t_up;
    p.sum_return += e.ret;
    if (e.t_up > rules.success_time && ++p.successes == rules.criterion) p.criterion_at = ep + 1;
    if (record) recorder.Snapshot(p.t_run, ep, *agent);
  }
  SetOutcome(run, p.control_steps, failure, fail_step);
  auto& rec = run.record;
  if (run.interrupted) {
    recorder.Abandon();
    return run;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& name : TrialMetricNames()) rec.metrics.emplace_back(name, nan);
  const auto count = static_cast<double>(episodes.size());
  double late = 0;
  const std::size_t late_n = std::min(episodes.size(), static_cast<std::size_t>(rules.late_episodes));
  for (std::size_t i = episodes.size() - late_n; i < episodes.size(); ++i) late += episodes[i].t_up;
  const std::vector<double> values = {p.criterion_at > 0 ? static_cast<double>(p.criterion_at) : nan,
                                      late_n > 0 ? late / static_cast<double>(late_n) : nan,
                                      count > 0 ? p.sum_t_up / count : nan,
                                      count > 0 ? p.sum_return / count : nan,
                                      static_cast<double>(p.successes),
                                      static_cast<double>(p.failures)};
  const auto& names = LearningMetricNames();
  for (std::size_t i = 0; i < names.size(); ++i) rec.metrics.emplace_back(names[i], rec.failed ? nan : values[i]);
  rec.wall_time = wall_at_start + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (recorder.active()) {
    rec.trajectory = RunDir::TrajectoryName(trial.key);
    recorder.Finish(data::TrialRecord(rec));
  }
  return run;
}

}  // namespace homeo::engine
