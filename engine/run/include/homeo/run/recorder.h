#pragma once
// Recording a trial's trajectory, outside the control loop: the recorder owns the series list
// (time series t, x, y, xhat, the world's state groups and controller signals; then snapshot
// time and parameter snapshots), the chunk buffers and the sink they go to.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "homeo/data/results_db.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/kinds/registry.h"
#include "homeo/learners/controller.h"
#include "homeo/robots/world.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {

/// Receives a trial's trajectory as it is produced (the single writer behind a queue).
/// A learning run's checkpoint in the run directory's checkpoints/: KEY.ckpt, the state, which
/// names its trajectory file's copy KEY.N.h5 (docs/storage.md "Checkpoints").
inline constexpr const char* kCheckpointSuffix = ".ckpt";

class TrajectorySink {
 public:
  virtual ~TrajectorySink() = default;
  virtual void Open(const std::string& key, const std::vector<data::SeriesSpec>& series,
                    const data::TrajectoryAttributes& attrs) = 0;
  virtual void Chunk(const std::string& key, data::TrajectoryChunk&& chunk) = 0;
  /// Ends the trial: final chunk, then its record (done or failed).
  virtual void Finish(const std::string& key, data::TrajectoryChunk&& last, data::TrialRecord&& record) = 0;
  /// The trial was interrupted: drop its file, leave it pending.
  virtual void Abandon(const std::string& key) = 0;
  /// Whether Checkpoint and Resume are kept (a run directory's writer); other sinks drop them.
  virtual bool KeepsCheckpoints() const { return false; }
  /// A learning run's checkpoint (docs/storage.md "Checkpoints"): after the chunks sent so far,
  /// keep a copy of the trial's file as `copy` (a name in the checkpoint directory; empty: the
  /// trial records no file), then `state` as the trial's checkpoint, which names that copy.
  virtual void Checkpoint(const std::string& /*key*/, std::string&& /*state*/, const std::string& /*copy*/) {}
  /// Opens the trial's file from the copy `copy` of its checkpoint, instead of a new one (Open).
  virtual void Resume(const std::string& key, const std::vector<data::SeriesSpec>& series, const std::string& copy) {
    (void)series;
    throw std::logic_error("this trajectory sink cannot resume " + key + " from " + copy);
  }
};

/// Records one trial. With a null sink it records nothing (every call is cheap).
class Recorder {
 public:
  Recorder(const Trial& trial, const StudySettings& study, const robots::World& world,
           const learners::Controller& controller, const StateLayout& layout, std::size_t chunk_rows,
           TrajectorySink* sink);
  bool active() const { return sink_ != nullptr; }
  /// Control step `step` (after the controller acted, before the world moves): x, y, the
  /// prediction of x made at the previous step, the world's state. Rows every record_every
  /// steps, parameter snapshots every snapshot_every steps; full chunks go to the sink.
  void Record(std::int64_t step, const Eigen::VectorXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& xhat_prev,
              const Eigen::VectorXd& state);
  /// The trial ends with `record`: the last chunk and the record go to the sink.
  void Finish(data::TrialRecord&& record);
  /// The trial was interrupted: its file is dropped.
  void Abandon();

 private:
  void Reserve();
  void Reserve(std::size_t series);
  /// The chunk to send; keeps the raw buffers of the series that travel encoded.
  data::TrajectoryChunk TakeChunk();
  /// Encodes and sends the snapshot series whose chunk is full.
  void SendFullSnapshots();
  /// Values in a full chunk of snapshot series `i`.
  std::size_t SnapshotChunkSize(std::size_t i) const;
  std::string key_;
  const StudySettings& study_;
  TrajectorySink* sink_;
  std::size_t chunk_rows_;
  std::vector<data::SeriesSpec> series_;
  std::vector<learners::SignalRef> signals_;
  std::vector<learners::NamedMatrix> params_;
  std::vector<std::size_t> group_columns_;  ///< columns of each state group, in order
  std::size_t signal_index_ = 0, snap_t_index_ = 0;
  data::TrajectoryChunk chunk_;
  std::size_t rows_in_chunk_ = 0;
};

}  // namespace homeo::engine
