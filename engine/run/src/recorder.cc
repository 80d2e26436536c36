#include "homeo/run/recorder.h"

#include <algorithm>
#include <cmath>

#include "homeo/core/build_info.h"

namespace homeo::engine {

Recorder::Recorder(const Trial& trial, const StudySettings& study, const robots::World& world,
                   const learners::Controller& controller, const StateLayout& layout, std::size_t chunk_rows,
                   TrajectorySink* sink)
    : key_(trial.key), study_(study), sink_(sink), chunk_rows_(chunk_rows) {
  if (!sink_) return;
  const int n = world.SensorCount(), m = world.MotorCount();
  // The rows and snapshots this trial will record (steps 0, k, 2k, ... below its step count): a
  // trial shorter than one chunk gets a chunk of its own length, so its file is sized by its rows.
  const std::int64_t steps = std::llround(study.duration / robots::kControlPeriod);
  const std::int64_t rows = std::max<std::int64_t>(1, (steps + study.record_every - 1) / study.record_every);
  const std::int64_t snaps = std::max<std::int64_t>(1, (steps + study.snapshot_every - 1) / study.snapshot_every);
  // Chunks of equal length, at most `chunk_rows` each: a trial of 10,000 rows gets three chunks of
  // 3,334 rather than two of 4,096 and a third padded from 1,808 (the padding would be encoded
  // and stored too).
  const auto most = std::max<std::int64_t>(1, static_cast<std::int64_t>(chunk_rows));
  const std::int64_t chunks = (rows + most - 1) / most;
  chunk_rows_ = static_cast<std::size_t>((rows + chunks - 1) / chunks);
  const int cr = static_cast<int>(chunk_rows_);
  const int expected_snaps = static_cast<int>(std::min<std::int64_t>(snaps, 1 << 30));
  // Time series first, then snapshot time and parameter snapshots.
  series_.push_back({"t", 0, 1, "s", {}, cr});
  series_.push_back({"x", 0, n, "", world.SensorNames(), cr});
  series_.push_back({"y", 0, m, "", world.MotorNames(), cr});
  series_.push_back({"xhat", 0, n, "", world.SensorNames(), cr});
  // A one-column group is a 1-D dataset (no column names), wider groups are 2-D.
  for (const auto& g : layout.groups()) {
    series_.push_back({g.dataset, 0, static_cast<int>(g.columns.size()), g.unit,
                       g.columns.size() > 1 ? g.columns : std::vector<std::string>{}, cr});
    group_columns_.push_back(g.columns.size());
  }
  signals_ = controller.Signals();
  signal_index_ = series_.size();
  for (const auto& sg : signals_) series_.push_back({"controller/" + sg.name, 0, 1, "", {}, cr});
  snap_t_index_ = series_.size();
  series_.push_back({"snapshot_t", 0, 1, "s", {}, 0, expected_snaps});
  params_ = controller.Parameters();
  for (const auto& nm : params_)
    series_.push_back(
        {nm.name, static_cast<int>(nm.value->rows()), static_cast<int>(nm.value->cols()), "", {}, 0, expected_snaps});

  // Snapshot series get chunks of at most what the file would choose (about 32 KiB along time,
  // at most 4096 snapshots, no more than the trial makes), of equal length like the rows', so a
  // whole trial's last chunk is full; the worker keeps each series' snapshots until its chunk is
  // full, then encodes and sends it (docs/storage.md "Encoding on the workers").
  for (std::size_t i = snap_t_index_; i < series_.size(); ++i) {
    const std::int64_t cap = data::ChunkRows(series_[i]);
    const std::int64_t parts = (expected_snaps + cap - 1) / cap;
    series_[i].chunk_rows = static_cast<int>((expected_snaps + parts - 1) / parts);
  }

  data::TrajectoryAttributes attrs{trial.key,        trial.seed,           study.name, ParamsJson(trial.params),
                                   homeo::Version(), homeo::ModelVersion()};
  chunk_.data.resize(series_.size());
  sink_->Open(key_, series_, attrs);
  Reserve();
}

void Recorder::Reserve() {
  for (std::size_t i = 0; i < series_.size(); ++i) Reserve(i);
}

void Recorder::Reserve(std::size_t i) {
  chunk_.data[i].reserve(data::ValuesPerRow(series_[i]) *
                         (i < snap_t_index_ ? chunk_rows_ : static_cast<std::size_t>(series_[i].chunk_rows)));
}

data::TrajectoryChunk Recorder::TakeChunk() {
  // Encoded series travel as their compressed block and keep their raw buffers here, so
  // full-rate recording does not allocate and fault in fresh pages for every chunk; the buffers
  // of the series that travel raw are replaced.
  data::TrajectoryChunk out = data::TakeForSending(chunk_);
  // The snapshots stay: they go, encoded, when their own chunks are full (SendFullSnapshots).
  for (std::size_t i = snap_t_index_; i < series_.size(); ++i) std::swap(out.data[i], chunk_.data[i]);
  for (std::size_t i = 0; i < series_.size(); ++i)
    if (chunk_.data[i].capacity() == 0) Reserve(i);
  return out;
}

std::size_t Recorder::SnapshotChunkSize(std::size_t i) const {
  return static_cast<std::size_t>(series_[i].chunk_rows) * data::ValuesPerRow(series_[i]);
}

void Recorder::SendFullSnapshots() {
  bool any = false;
  for (std::size_t i = snap_t_index_; i < series_.size() && !any; ++i) {
    const std::size_t full = SnapshotChunkSize(i);
    any = full > 0 && chunk_.data[i].size() == full;
  }
  if (!any) return;
  data::TrajectoryChunk snaps;
  snaps.data.resize(series_.size());
  for (std::size_t i = snap_t_index_; i < series_.size(); ++i) {
    const std::size_t full = SnapshotChunkSize(i);
    if (full > 0 && chunk_.data[i].size() == full) std::swap(snaps.data[i], chunk_.data[i]);
  }
  data::EncodeFullChunks(snaps, series_, false);
  // Each encoded series' buffer comes back empty with its capacity, for the next chunk.
  for (std::size_t i = snap_t_index_; i < series_.size(); ++i)
    if (i < snaps.encoded.size() && snaps.encoded[i].rows > 0) std::swap(snaps.data[i], chunk_.data[i]);
  sink_->Chunk(key_, std::move(snaps));
}

void Recorder::Record(std::int64_t step, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                      const Eigen::VectorXd& xhat_prev, const Eigen::VectorXd& state) {
  if (!sink_) return;
  auto& d = chunk_.data;
  if (step % study_.record_every == 0) {
    d[0].push_back(static_cast<double>(step) * robots::kControlPeriod);
    d[1].insert(d[1].end(), x.data(), x.data() + x.size());
    d[2].insert(d[2].end(), y.data(), y.data() + y.size());
    d[3].insert(d[3].end(), xhat_prev.data(), xhat_prev.data() + xhat_prev.size());
    Eigen::Index k = 0;
    for (std::size_t g = 0; g < group_columns_.size(); ++g)
      for (std::size_t c = 0; c < group_columns_[g]; ++c) d[4 + g].push_back(state[k++]);
    for (std::size_t i = 0; i < signals_.size(); ++i) d[signal_index_ + i].push_back(*signals_[i].value);
    ++rows_in_chunk_;
  }
  if (step % study_.snapshot_every == 0) {
    d[snap_t_index_].push_back(static_cast<double>(step) * robots::kControlPeriod);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const Eigen::MatrixXd& mat = *params_[i].value;
      auto& out = d[snap_t_index_ + 1 + i];
      for (Eigen::Index r = 0; r < mat.rows(); ++r)
        for (Eigen::Index c = 0; c < mat.cols(); ++c) out.push_back(mat(r, c));  // row-major
    }
    SendFullSnapshots();
  }
  if (rows_in_chunk_ >= chunk_rows_) {
    data::EncodeFullChunks(chunk_, series_, false);  // compress here, in parallel, not in the writer
    sink_->Chunk(key_, TakeChunk());
    rows_in_chunk_ = 0;
  }
}

void Recorder::Finish(data::TrialRecord&& record) {
  if (!sink_) return;
  // Every series' last chunk, rows and snapshots alike, padded to full size: with chunks of equal
  // length the padding is a few rows at most, unless the trial ended early.
  data::EncodeFullChunks(chunk_, series_, true);
  sink_->Finish(key_, std::move(chunk_), std::move(record));
  sink_ = nullptr;
}

void Recorder::Abandon() {
  if (!sink_) return;
  sink_->Abandon(key_);
  sink_ = nullptr;
}

}  // namespace homeo::engine
