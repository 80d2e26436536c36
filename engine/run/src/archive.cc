#include "homeo/run/archive.h"

#include <toml++/toml.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "homeo/core/build_info.h"
#include "homeo/core/number_text.h"
#include "homeo/data/trajectory_file.h"
#include "homeo/run/filesystem.h"
#include "homeo/run/run_dir.h"

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Cell(const data::ResultsDb::Table& t, std::size_t col = 0) {
  return t.rows.empty() || !t.rows[0][col] ? std::string() : *t.rows[0][col];
}

/// A TOML float (always with a point: "12" would read back as an integer).
std::string RealText(double v) {
  std::string t = ShortestText(v);
  if (t.find_first_of(".eEni") == std::string::npos) t += ".0";
  return t;
}

std::string ArchiveText(const ArchiveInfo& a) {
  std::ostringstream o;
  o << "# A study archived by `homeo archive` (docs/reproduction.md \"The archive\"): its results\n"
    << "# database without trajectories, the spec it ran and where it came from. Not meant to be edited.\n"
    << "study = " << Quoted(a.study) << "\nspec = " << Quoted(a.spec) << "\nspec_hash = " << Quoted(a.spec_hash)
    << "\nhomeo_version = " << Quoted(a.homeo_version) << "\ncommit = " << Quoted(a.commit)
    << "\nmodel_version = " << Quoted(a.model_version) << "\nkey_version = " << a.key_version
    << "\narchived_at = " << Quoted(a.archived_at) << "\ncommand = " << Quoted(a.command)
    << "\nmachine = " << Quoted(a.machine) << "\ntrials = " << a.trials << "\ndone = " << a.done
    << "\nfailed = " << a.failed << "\ncore_seconds = " << RealText(a.core_seconds)
    << "\nwall_seconds = " << RealText(a.wall_seconds) << "\nfirst_finished = " << Quoted(a.first_finished)
    << "\nlast_finished = " << Quoted(a.last_finished) << "\n";
  return o.str();
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

ArchiveInfo ArchiveRun(const ArchiveRequest& req) {
  RunDir run = RunDir::OpenReadOnly(req.run);
  if (ReadArchiveInfo(req.run)) throw BadInput(req.run.string() + " is an archive entry already");
  data::ResultsDb& db = run.db();
  const auto counts = db.Counts();
  if (counts.pending > 0)
    throw BadInput(req.run.string() + " has " + std::to_string(counts.pending) +
                   " trials pending: finish the run (homeo resume " + req.run.string() + ") before archiving it");
  if (counts.done + counts.failed == 0) throw BadInput(req.run.string() + " has no finished trial to archive");
  const std::string spec_text = ReadText(run.SpecFile());
  if (!req.spec.empty()) {
    if (!fs::is_regular_file(req.spec)) throw BadInput("--spec " + req.spec + ": no such file");
    if (ReadText(req.spec) != spec_text)
      throw BadInput(req.run.string() + " ran another spec than " + req.spec +
                     " (its study.toml differs): archive a run of the shipped spec");
  }
  const Spec spec = run.StoredSpec();

  ArchiveInfo a;
  a.study = spec.study.name;
  a.spec = req.spec;
  a.spec_hash = spec.hash;
  a.model_version = db.Meta("model_version").value_or(ModelVersion());
  a.key_version = run.KeyVersion();
  a.commit = GitCommit();
  a.homeo_version = Version();
  // The homeo that ran the trials, as their trajectory files say (the archiver may be newer).
  const auto first = db.Query(
      "SELECT trajectory FROM trials WHERE active = 1 AND status = 'done' AND trajectory IS NOT NULL ORDER BY key "
      "LIMIT 1");
  if (const std::string t = Cell(first); !t.empty() && fs::exists(run.path() / t)) {
    const std::string ran = data::ReadRootAttribute((run.path() / t).string(), "homeo_version");
    if (!ran.empty() && ran != a.homeo_version) a.homeo_version = ran + " (archived by " + a.homeo_version + ")";
  }
  a.archived_at = UtcNow();
  a.command = req.command.empty() ? "homeo run " + (req.spec.empty() ? std::string("SPEC") : req.spec) : req.command;
  if (req.machine.empty()) {
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    a.machine = std::string(host) + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
  } else {
    a.machine = req.machine;
  }
  a.wall_seconds = req.wall_seconds;
  a.trials = counts.done + counts.failed;
  a.done = counts.done;
  a.failed = counts.failed;
  const auto sums = db.Query(
      "SELECT quote(coalesce(sum(wall_time), 0)), min(finished_at), max(finished_at) FROM trials WHERE active = 1");
  a.core_seconds = std::strtod(Cell(sums, 0).c_str(), nullptr);
  a.first_finished = Cell(sums, 1);
  a.last_finished = Cell(sums, 2);

  // Made beside the destination, then renamed into place whole.
  const fs::path dest = fs::absolute(req.dest);
  fs::create_directories(dest.parent_path());
  const fs::path work = dest.parent_path() / ("." + dest.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  try {
    db.SnapshotTo((work / "results.sqlite").string());  // VACUUM INTO: compact, one file
    {
      auto w = data::ResultsDb::OpenWriter((work / "results.sqlite").string(), true);
      w.SetMeta("archived_at", a.archived_at);
    }
    WriteFileDurably(work / "study.toml", spec_text);
    WriteFileDurably(work / kArchiveFile, ArchiveText(a));
    const fs::path old = dest.parent_path() / ("." + dest.filename().string() + ".old-" + std::to_string(::getpid()));
    if (fs::exists(dest)) fs::rename(dest, old);
    fs::rename(work, dest);
    fs::remove_all(old);
    SyncDirectory(dest.parent_path());
  } catch (...) {
    std::error_code ec;
    fs::remove_all(work, ec);
    throw;
  }
  return a;
}

std::optional<ArchiveInfo> ReadArchiveInfo(const fs::path& dir) {
  const fs::path p = dir / kArchiveFile;
  if (!fs::is_regular_file(p)) return std::nullopt;
  toml::table t;
  try {
    t = toml::parse_file(p.string());
  } catch (const toml::parse_error& e) {
    throw BadInput(p.string() + ": " + std::string(e.description()));
  }
  ArchiveInfo a;
  a.study = t["study"].value_or(std::string());
  a.spec = t["spec"].value_or(std::string());
  a.spec_hash = t["spec_hash"].value_or(std::string());
  a.homeo_version = t["homeo_version"].value_or(std::string());
  a.commit = t["commit"].value_or(std::string());
  a.model_version = t["model_version"].value_or(std::string());
  a.key_version = static_cast<int>(t["key_version"].value_or(std::int64_t{0}));
  a.archived_at = t["archived_at"].value_or(std::string());
  a.command = t["command"].value_or(std::string());
  a.machine = t["machine"].value_or(std::string());
  a.trials = t["trials"].value_or(std::int64_t{0});
  a.done = t["done"].value_or(std::int64_t{0});
  a.failed = t["failed"].value_or(std::int64_t{0});
  a.core_seconds = t["core_seconds"].value_or(0.0);
  a.wall_seconds = t["wall_seconds"].value_or(0.0);
  a.first_finished = t["first_finished"].value_or(std::string());
  a.last_finished = t["last_finished"].value_or(std::string());
  return a;
}

}  // namespace homeo::engine
