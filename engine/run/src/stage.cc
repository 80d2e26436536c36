#include "homeo/run/stage.h"

#include <cstdlib>
#include <fstream>
#include <map>
#include <set>

#include "homeo/data/storage_error.h"
#include "homeo/run/filesystem.h"
#include "learning_run.h"

namespace fs = std::filesystem;

namespace homeo::engine {

fs::path ResolveScratch(const std::string& scratch, const fs::path& out) {
  if (scratch.empty() || scratch == "none") return {};
  if (scratch != "auto") {
    const fs::path p(scratch);
    if (!fs::is_directory(p)) throw BadInput("--scratch " + scratch + ": no such directory");
    if (const auto net = NetworkFilesystemOf(p))
      throw BadInput("--scratch " + scratch + " is on a network filesystem (" + *net + "): scratch must be local");
    return fs::absolute(p);
  }
  if (!NetworkFilesystemOf(out)) return {};
  for (const char* var : {"HOMEO_SCRATCH", "SLURM_TMPDIR", "TMPDIR"}) {
    const char* v = std::getenv(var);
    if (v && *v && fs::is_directory(v) && !NetworkFilesystemOf(v)) return fs::absolute(v);
  }
  if (fs::is_directory("/tmp") && !NetworkFilesystemOf("/tmp")) return "/tmp";
  throw BadInput(NetworkFilesystemRefusal(out, NetworkFilesystemOf(out).value_or("?")) +
                 "; --scratch auto found no local scratch ($HOMEO_SCRATCH, $SLURM_TMPDIR, $TMPDIR, /tmp): give "
                 "--scratch PATH");
}

namespace {

/// The trajectories of a database's ended trials, relative to its run directory.
std::vector<std::string> EndedTrajectories(const fs::path& db_path) {
  std::vector<std::string> out;
  data::ResultsDb db = data::ResultsDb::OpenReader(db_path.string());
  for (const auto& r :
       db.Query("SELECT trajectory FROM trials WHERE trajectory IS NOT NULL AND status != 'pending' ORDER BY key").rows)
    if (r[0]) out.push_back(*r[0]);
  return out;
}

/// Whether `to` lacks `from` (missing, or another size: a short file of an earlier attempt).
bool Lacks(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (!fs::exists(to, ec)) return true;
  return fs::file_size(from, ec) != fs::file_size(to, ec);
}

/// The checkpoint files of `dir` (a run directory's checkpoints/) and the copy each names, read
/// from its first line; a checkpoint being replaced may be missing its copy for a moment.
std::map<std::string, std::string> CheckpointsIn(const fs::path& dir) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != kCheckpointSuffix) continue;
    if (const auto header = ReadCheckpointHeader(e.path())) out[e.path().filename().string()] = header->copy;
  }
  return out;
}

/// Places the checkpoints of `from` (with the copies they name) into `to`, each copy before the
/// checkpoint naming it, and removes from `to` what `from` no longer has (trials that ended).
void PlaceCheckpoints(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (!fs::is_directory(from, ec)) return;
  fs::create_directories(to);
  std::set<std::string> placed;
  for (const auto& [name, copy] : CheckpointsIn(from)) {
    // The writer may replace a checkpoint while this runs: a copy that vanished is taken by the
    // next publication, and the checkpoint naming it is not placed before its copy.
    if (!copy.empty()) {
      if (!fs::exists(from / copy, ec)) continue;
      try {
        if (Lacks(from / copy, to / copy)) PlaceFile(from / copy, to / copy, false);
      } catch (const std::exception&) {
        if (fs::exists(from / copy, ec)) throw;
        continue;
      }
      placed.insert(copy);
    }
    PlaceFile(from / name, to / name, false);  // the same size as the last one: always placed
    placed.insert(name);
  }
  for (const auto& e : fs::directory_iterator(to, ec))
    if (!placed.count(e.path().filename().string())) fs::remove(e.path(), ec);
}

}  // namespace

void SeedStage(RunDir& out, const fs::path& stage) {
  fs::create_directories(stage);
  if (!fs::exists(out.Results())) return;
  // A database someone ran live in `out` itself: fold its WAL in first (only on a local disk).
  if (fs::exists(out.Results().string() + "-wal")) {
    if (const auto net = NetworkFilesystemOf(out.path()))
      throw RunDirError(out.path().string() +
                        " holds a live results database (results.sqlite-wal) on a network "
                        "filesystem (" +
                        *net + "): it was not published by homeo; copy it to a local disk first");
    data::ResultsDb::OpenWriter(out.Results().string()).UseRollbackJournal();
  }
  const fs::path db = stage / out.Results().filename();
  CopyFileDurably(out.Results(), db);
  fs::create_directories(stage / out.Trajectories().filename());
  for (const auto& t : EndedTrajectories(db))
    if (fs::exists(out.path() / t)) CopyFileDurably(out.path() / t, stage / t);
  // Learning runs resume in the stage from the checkpoints published before.
  const fs::path ckpt = stage / out.Checkpoints().filename();
  fs::create_directories(ckpt);
  for (const auto& [name, copy] : CheckpointsIn(out.Checkpoints())) {
    if (!copy.empty() && !fs::exists(out.Checkpoints() / copy)) continue;
    if (!copy.empty()) CopyFileDurably(out.Checkpoints() / copy, ckpt / copy);
    CopyFileDurably(out.Checkpoints() / name, ckpt / name);
  }
}

void Publish(const fs::path& stage, RunDir& out) {
  RunDir from = RunDir::OpenReadOnly(stage);
  const fs::path snap = stage / ".publish.sqlite";
  std::error_code ec;
  fs::remove(snap, ec);
  from.db().SnapshotTo(snap.string());
  for (const auto& t : EndedTrajectories(snap))
    if (fs::exists(stage / t) && Lacks(stage / t, out.path() / t)) PlaceFile(stage / t, out.path() / t, false);
  PlaceCheckpoints(from.Checkpoints(), out.Checkpoints());
  PlaceFile(from.SpecFile(), out.SpecFile(), false);
  if (fs::exists(from.RatesFile()))
    PlaceFile(from.RatesFile(), out.RatesFile(), false);  // before the database records it
  // A -wal beside the database renamed in would be replayed into it: only homeo's published
  // files may be there (a writer of ours never opens them in WAL mode, docs/cluster.md).
  if (fs::exists(out.Results().string() + "-wal"))
    throw RunDirError(out.path().string() +
                      " has a live results database (results.sqlite-wal) opened by another "
                      "program: not publishing over it");
  PlaceFile(snap, out.Results(), false);
  fs::remove(snap, ec);
}

}  // namespace homeo::engine
