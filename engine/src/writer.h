#pragma once
// The single writer of a run directory: owns every open HDF5 trajectory file and the SQLite
// write connection; workers hand it trajectory chunks and finished trial records by queue.

#include <tbb/concurrent_queue.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "homeo/data/results_db.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/engine/trial.h"

namespace homeo::engine {

/// Messages from workers to the single writer thread.
struct WriterMsg {
  enum Kind { kOpen, kChunk, kFinish, kAbandon, kStop } kind = kStop;
  std::string key;
  std::vector<data::SeriesSpec> series;
  data::TrajectoryAttributes attrs;
  data::TrajectoryChunk chunk;
  data::TrialRecord record;
};

/// The single writer: owns every open HDF5 file and the SQLite write connection.
class Writer final : public TrajectorySink {
 public:
  /// `db` may be null: trajectories only (benchmarks).
  Writer(std::filesystem::path dir, data::ResultsDb* db) : dir_(std::move(dir)), db_(db) {
    queue_.set_capacity(256);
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
    queue_.push(std::move(m));
  }
  void Chunk(const std::string& key, data::TrajectoryChunk&& chunk) override {
    WriterMsg m;
    m.kind = WriterMsg::kChunk;
    m.key = key;
    m.chunk = std::move(chunk);
    queue_.push(std::move(m));
  }
  void Finish(const std::string& key, data::TrajectoryChunk&& last, data::TrialRecord&& rec) override {
    WriterMsg m;
    m.kind = WriterMsg::kFinish;
    m.key = key;
    m.chunk = std::move(last);
    m.record = std::move(rec);
    queue_.push(std::move(m));
  }
  void Abandon(const std::string& key) override {
    WriterMsg m;
    m.kind = WriterMsg::kAbandon;
    m.key = key;
    queue_.push(std::move(m));
  }
  void Stop() {
    if (thread_.joinable()) {
      queue_.push(WriterMsg{});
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
        files_[m.key] = std::make_unique<data::TrajectoryFile>((dir_ / TrajectoryPath(m.key)).string(), m.series, m.attrs);
        break;
      case WriterMsg::kChunk:
        files_.at(m.key)->Append(m.chunk);
        break;
      case WriterMsg::kFinish: {
        auto it = files_.find(m.key);
        if (it != files_.end()) {
          it->second->Append(m.chunk);
          it->second->Commit();  // HDF5 renamed into place before the trial becomes done
          files_.erase(it);
        }
        if (!db_) {
          (m.record.failed ? nfailed_ : done_).fetch_add(1);
          break;
        }
        if (!in_txn_) {
          db_->Begin();
          in_txn_ = true;
        }
        db_->Record(m.record);
        pending_.push_back(m.record.failed);
        break;
      }
      case WriterMsg::kAbandon:
        files_.erase(m.key);  // destructor removes the .tmp file
        break;
      case WriterMsg::kStop:
        break;
    }
  }
  void CommitBatch() {
    if (!in_txn_) return;
    db_->Commit();
    in_txn_ = false;
    for (bool f : pending_) (f ? nfailed_ : done_).fetch_add(1);
    pending_.clear();
  }
  void Loop() {
    bool stop = false;
    while (!stop) {
      WriterMsg m;
      queue_.pop(m);
      int handled = 0;
      for (;;) {
        if (m.kind == WriterMsg::kStop) stop = true;
        if (!failed_) {
          try {
            Handle(m);
          } catch (const std::exception& e) {
            std::lock_guard<std::mutex> g(mu_);
            error_ = e.what();
            failed_ = true;
          }
        }
        if (stop || ++handled >= 512 || !queue_.try_pop(m)) break;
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

  std::filesystem::path dir_;
  data::ResultsDb* db_;
  tbb::concurrent_bounded_queue<WriterMsg> queue_;
  std::thread thread_;
  std::map<std::string, std::unique_ptr<data::TrajectoryFile>> files_;
  bool in_txn_ = false;
  std::vector<bool> pending_;
  std::atomic<std::int64_t> done_{0}, nfailed_{0};
  mutable std::mutex mu_;
  std::string error_;
  std::atomic<bool> failed_{false};
};

}  // namespace homeo::engine
