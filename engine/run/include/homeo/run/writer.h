#pragma once
// The single writer of a run directory: owns every open HDF5 trajectory file and the SQLite
// write connection; workers hand it trajectory chunks and finished trial records by queue.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/data/trajectory_file.h"
#include <functional>

#include "homeo/run/filesystem.h"
#include "homeo/run/recorder.h"

namespace homeo::engine {

/// A bounded blocking FIFO (mutex + condition variables). One message per chunk of thousands of
/// steps goes through it, so simplicity beats lock-freedom; and unlike TBB's queue, whose page
/// recycling goes through an uninstrumented allocator, ThreadSanitizer can check it.
template <class T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity) {}
  void Push(T&& v) {
    std::unique_lock<std::mutex> lock(mu_);
    not_full_.wait(lock, [&] { return items_.size() < capacity_; });
    items_.push_back(std::move(v));
    not_empty_.notify_one();
  }
  void Pop(T& out) {
    std::unique_lock<std::mutex> lock(mu_);
    not_empty_.wait(lock, [&] { return !items_.empty(); });
    TakeFront(out);
  }
  bool TryPop(T& out) {
    std::lock_guard<std::mutex> lock(mu_);
    if (items_.empty()) return false;
    TakeFront(out);
    return true;
  }

 private:
  void TakeFront(T& out) {
    out = std::move(items_.front());
    items_.pop_front();
    not_full_.notify_one();
  }
  std::size_t capacity_;
  std::mutex mu_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;
};

/// Messages from workers to the single writer thread.
struct WriterMsg {
  enum Kind { kOpen, kChunk, kFinish, kAbandon, kCheckpoint, kResume, kStop } kind = kStop;
  std::string key;
  std::string state, copy;  ///< kCheckpoint: the state to keep and its file's copy; kResume: the copy
  std::vector<data::SeriesSpec> series;
  data::TrajectoryAttributes attrs;
  data::TrajectoryChunk chunk;
  data::TrialRecord record;
};

/// The single writer: owns every open HDF5 file and the SQLite write connection.
class Writer final : public TrajectorySink {
 public:
  /// `path_of(key)` is where a trial's trajectory file goes (RunDir::Trajectory); `db` may be
  /// null: trajectories only (benchmarks).
  /// `checkpoints`: where learning runs' checkpoints are kept (RunDir::Checkpoints(); empty: none).
  Writer(std::function<std::string(const std::string&)> path_of, data::ResultsDb* db,
         std::filesystem::path checkpoints = {})
      : path_of_(std::move(path_of)), db_(db), checkpoints_(std::move(checkpoints)) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~Writer() override { Stop(); }

  void Open(const std::string& key, const std::vector<data::SeriesSpec>& series,
            const data::TrajectoryAttributes& attrs) override {
    WriterMsg m;
    m.kind = WriterMsg::kOpen;
    m.key = key;
    m.series = series;
    m.attrs = attrs;
    queue_.Push(std::move(m));
  }
  void Chunk(const std::string& key, data::TrajectoryChunk&& chunk) override {
    WriterMsg m;
    m.kind = WriterMsg::kChunk;
    m.key = key;
    m.chunk = std::move(chunk);
    queue_.Push(std::move(m));
  }
  void Finish(const std::string& key, data::TrajectoryChunk&& last, data::TrialRecord&& rec) override {
    WriterMsg m;
    m.kind = WriterMsg::kFinish;
    m.key = key;
    m.chunk = std::move(last);
    m.record = std::move(rec);
    queue_.Push(std::move(m));
  }
  void Abandon(const std::string& key) override {
    WriterMsg m;
    m.kind = WriterMsg::kAbandon;
    m.key = key;
    queue_.Push(std::move(m));
  }
  bool KeepsCheckpoints() const override { return !checkpoints_.empty(); }
  void Checkpoint(const std::string& key, std::string&& state, const std::string& copy) override {
    if (checkpoints_.empty()) return;
    WriterMsg m;
    m.kind = WriterMsg::kCheckpoint;
    m.key = key;
    m.state = std::move(state);
    m.copy = copy;
    queue_.Push(std::move(m));
  }
  void Resume(const std::string& key, const std::vector<data::SeriesSpec>& series, const std::string& copy) override {
    WriterMsg m;
    m.kind = WriterMsg::kResume;
    m.key = key;
    m.series = series;
    m.copy = copy;
    queue_.Push(std::move(m));
  }
  void Stop() {
    if (thread_.joinable()) {
      WriterMsg stop;
      queue_.Push(std::move(stop));
      thread_.join();
    }
  }
  /// First storage error, if any ("" when none).
  std::string error() const {
    std::lock_guard<std::mutex> g(mu_);
    return error_;
  }
  bool failed() const { return failed_.load(); }
  std::int64_t committed_done() const { return done_.load(); }
  std::int64_t committed_failed() const { return nfailed_.load(); }

 private:
  void Handle(WriterMsg& m) {
    switch (m.kind) {
      case WriterMsg::kOpen:
        files_[m.key] = std::make_unique<data::TrajectoryFile>(path_of_(m.key), m.series, m.attrs);
        break;
      case WriterMsg::kChunk:
        files_.at(m.key)->Append(m.chunk);
        break;
      case WriterMsg::kFinish: {
        auto it = files_.find(m.key);
        if (it != files_.end()) {
          if (!m.chunk.data.empty()) it->second->Append(m.chunk);
          m.record.trajectory_rows = it->second->Rows();  // what resume and merge check the file against
          it->second->Commit();                           // HDF5 renamed into place before the trial becomes done
          files_.erase(it);
        }
        if (!db_) {
          (m.record.failed ? nfailed_ : done_).fetch_add(1);
          break;
        }
        if (!txn_) txn_.emplace(*db_);  // one transaction per batch of finished trials
        db_->Record(m.record);
        pending_.push_back(m.record.failed);
        ended_.push_back(m.key);
        break;
      }
      case WriterMsg::kAbandon:
        files_.erase(m.key);  // destructor removes the .tmp file
        break;
      case WriterMsg::kCheckpoint: {
        // The copy first, then the state naming it (the commit point), then the copy it replaces.
        auto it = files_.find(m.key);
        if (!m.copy.empty() && it != files_.end()) it->second->SaveCopy((checkpoints_ / m.copy).string());
        WriteFileDurably(checkpoints_ / (m.key + kCheckpointSuffix), m.state);
        std::string& last = copies_[m.key];
        std::error_code ec;
        if (!last.empty() && last != m.copy) std::filesystem::remove(checkpoints_ / last, ec);
        last = m.copy;
        break;
      }
      case WriterMsg::kResume:
        files_[m.key] = data::TrajectoryFile::Resume(path_of_(m.key), m.series, (checkpoints_ / m.copy).string());
        copies_[m.key] = m.copy;
        break;
      case WriterMsg::kStop:
        break;
    }
  }
  void CommitBatch() {
    if (!txn_) return;
    txn_->Commit();
    txn_.reset();
    for (bool f : pending_) (f ? nfailed_ : done_).fetch_add(1);
    pending_.clear();
    // An ended trial's checkpoint is not needed once its record is committed.
    if (!checkpoints_.empty())
      for (const auto& key : ended_) {
        std::error_code ec;
        std::filesystem::remove(checkpoints_ / (key + kCheckpointSuffix), ec);
        if (auto c = copies_.find(key); c != copies_.end()) {
          if (!c->second.empty()) std::filesystem::remove(checkpoints_ / c->second, ec);
          copies_.erase(c);
        }
      }
    ended_.clear();
  }
  void Loop() {
    bool stop = false;
    while (!stop) {
      WriterMsg m;
      queue_.Pop(m);
      int handled = 0;
      for (;;) {
        if (m.kind == WriterMsg::kStop) stop = true;
        if (!failed_) {
          try {
            Handle(m);
          } catch (const std::exception& e) {
            {
              std::lock_guard<std::mutex> g(mu_);
              error_ = e.what();
              failed_ = true;
            }
            // Trials finished before the failure are whole: keep them if the database still
            // can (a full disk may refuse this too; then they simply run again on resume).
            try {
              CommitBatch();
            } catch (const std::exception&) {}
          }
        }
        if (stop || ++handled >= 512 || !queue_.TryPop(m)) break;
      }
      if (!failed_) {
        try {
          CommitBatch();
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> g(mu_);
          error_ = e.what();
          failed_ = true;
        }
      }
    }
    files_.clear();
  }

  std::function<std::string(const std::string&)> path_of_;
  data::ResultsDb* db_;
  const std::filesystem::path checkpoints_;  ///< empty: checkpoints are not kept
  BoundedQueue<WriterMsg> queue_{256};
  std::thread thread_;
  std::map<std::string, std::unique_ptr<data::TrajectoryFile>> files_;
  std::optional<data::Transaction> txn_;  ///< open while a batch is being recorded
  std::vector<bool> pending_;
  std::vector<std::string> ended_;             ///< keys of pending_, whose checkpoints go after the commit
  std::map<std::string, std::string> copies_;  ///< a trial's file copy of its last checkpoint
  std::atomic<std::int64_t> done_{0}, nfailed_{0};
  mutable std::mutex mu_;
  std::string error_;
  std::atomic<bool> failed_{false};
};

}  // namespace homeo::engine
