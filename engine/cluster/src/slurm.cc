#include "homeo/cluster/slurm.h"

#include "homeo/run/rates.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <toml++/toml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include "homeo/core/build_info.h"
#include "homeo/data/storage_error.h"
#include "homeo/run/filesystem.h"
#include "homeo/run/shard.h"

extern char** environ;

namespace fs = std::filesystem;

namespace homeo::engine {
namespace {

constexpr const char* kSlurmDir = "slurm";
constexpr const char* kManifest = "manifest.toml";
constexpr const char* kSpec = "study.toml";
constexpr const char* kArrayScript = "array.sbatch";
constexpr const char* kMergeScript = "merge.sbatch";
constexpr const char* kLogs = "logs";
constexpr const char* kRates = "rates.toml";  // the calibration the shards are split by
constexpr std::int64_t kMaxPlan = 1000000;    // trials a cluster run may have (homeo run's default is 100,000)

/// 'text' for sh, single quotes escaped.
std::string ShQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// A TOML basic string.
std::string TomlString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      out += std::string("\\") + c;
    else if (c == '\n')
      out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20)
      out += ' ';
    else
      out += c;
  }
  return out + "\"";
}

template <class T>
std::string TomlArray(const std::vector<T>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + std::to_string(v[i]);
  return out + "]";
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::ostringstream o;
  o << std::put_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  return o.str();
}

/// Seconds of a Slurm time limit ("MM", "MM:SS", "HH:MM:SS", "D-HH", "D-HH:MM", "D-HH:MM:SS");
/// none for "" or a text that is none of these.
std::optional<double> TimeLimitSeconds(const std::string& t) {
  if (t.empty()) return std::nullopt;
  long days = 0;
  std::string rest = t;
  const auto dash = t.find('-');
  std::vector<long> parts;
  try {
    if (dash != std::string::npos) {
      days = std::stol(t.substr(0, dash));
      rest = t.substr(dash + 1);
    }
    std::stringstream ss(rest);
    std::string p;
    while (std::getline(ss, p, ':')) {
      if (p.empty() || p.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
      parts.push_back(std::stol(p));
    }
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (parts.empty() || parts.size() > 3) return std::nullopt;
  double s = 0;
  if (dash != std::string::npos) {  // D-HH[:MM[:SS]]
    const long h = parts[0], m = parts.size() > 1 ? parts[1] : 0, sec = parts.size() > 2 ? parts[2] : 0;
    s = ((static_cast<double>(days) * 24 + static_cast<double>(h)) * 60 + static_cast<double>(m)) * 60 +
        static_cast<double>(sec);
  } else if (parts.size() == 1) {  // MM
    s = static_cast<double>(parts[0]) * 60;
  } else if (parts.size() == 2) {  // MM:SS
    s = static_cast<double>(parts[0]) * 60 + static_cast<double>(parts[1]);
  } else {  // HH:MM:SS
    s = (static_cast<double>(parts[0]) * 60 + static_cast<double>(parts[1])) * 60 + static_cast<double>(parts[2]);
  }
  return s;
}

/// "0-3", "1,3,5-7": the indices as Slurm's --array list.
std::string ArrayList(const std::vector<int>& shards) {
  std::string out;
  for (std::size_t i = 0; i < shards.size();) {
    std::size_t j = i;
    while (j + 1 < shards.size() && shards[j + 1] == shards[j] + 1) ++j;
    if (!out.empty()) out += ",";
    out += std::to_string(shards[i]);
    if (j > i) out += "-" + std::to_string(shards[j]);
    i = j + 1;
  }
  return out;
}

std::string ArraySpec(const SlurmRequest& r, const std::vector<int>& shards) {
  std::string s = ArrayList(shards);
  if (r.parallel > 0) s += "%" + std::to_string(r.parallel);
  return s;
}

std::vector<std::string> SplitWords(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

/// The #SBATCH lines both scripts share.
std::string CommonHeader(const SlurmRequest& r) {
  std::string h;
  if (!r.partition.empty()) h += "#SBATCH --partition=" + r.partition + "\n";
  if (!r.account.empty()) h += "#SBATCH --account=" + r.account + "\n";
  for (const auto& w : SplitWords(r.extra_sbatch)) h += "#SBATCH " + w + "\n";
  return h;
}

/// What a program printed and how it ended.
struct Ran {
  int code = 0;  ///< exit status (128 + signal when killed)
  std::string out, err;
};

/// Runs a program (no shell) and collects stdout and stderr (both at once, so neither fills up).
Ran RunProgram(const std::vector<std::string>& argv) {
  int out_pipe[2] = {-1, -1}, err_pipe[2] = {-1, -1};
  if (pipe2(out_pipe, O_CLOEXEC) != 0) throw SlurmError("cannot create a pipe: " + std::string(std::strerror(errno)));
  if (pipe2(err_pipe, O_CLOEXEC) != 0) {
    close(out_pipe[0]);
    close(out_pipe[1]);
    throw SlurmError("cannot create a pipe: " + std::string(std::strerror(errno)));
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err_pipe[1], 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(out_pipe[1]);
  close(err_pipe[1]);
  if (rc != 0) {
    close(out_pipe[0]);
    close(err_pipe[0]);
    throw SlurmError("cannot run " + argv[0] + ": " + std::strerror(rc) + " (is Slurm installed and on PATH?)");
  }
  Ran ran;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* into[2] = {&ran.out, &ran.err};
  int open_fds = 2;
  while (open_fds > 0) {
    if (poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buf[4096];
      const ssize_t n = read(fds[i].fd, buf, sizeof buf);
      if (n > 0) {
        into[i]->append(buf, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      }
    }
  }
  for (auto& f : fds)
    if (f.fd >= 0) close(f.fd);
  int status = 0;
  pid_t w;
  while ((w = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {}
  if (w != pid) throw SlurmError("cannot wait for " + argv[0] + ": " + std::strerror(errno));
  ran.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return ran;
}

std::string CommandLine(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv)
    s += (s.empty() ? "" : " ") + (a.find_first_of(" '\"$*?") == std::string::npos ? a : ShQuote(a));
  return s;
}

/// sbatch --parsable: "ID" or "ID;cluster".
std::string Submit(const std::vector<std::string>& argv) {
  const Ran ran = RunProgram(argv);
  std::string id = ran.out.substr(0, ran.out.find_first_of(";\n"));
  if (ran.code != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw SlurmError(CommandLine(argv) + " failed (exit " + std::to_string(ran.code) + "): " + ran.out + ran.err);
  return id;
}

std::string ManifestText(const SlurmManifest& m) {
  const SlurmRequest& o = m.options;
  std::ostringstream s;
  s << "# A study submitted to Slurm by homeo slurm (docs/cluster.md). Read by homeo slurm --resubmit,\n"
    << "# homeo merge and homeo status; not meant to be edited.\n"
    << "study = " << TomlString(m.study) << "\nspec_hash = " << TomlString(m.spec_hash)
    << "\nmodel_version = " << TomlString(m.model_version) << "\nkey_version = " << m.key_version
    << "\ntasks = " << m.tasks << "\ntrials = " << TomlArray(m.trials)
    << "\n\n[rates]\nfingerprint = " << TomlString(m.rates_fingerprint) << "\nsource = " << TomlString(m.rates_source)
    << "\nmeasured = " << TomlString(m.rates_measured) << "\nhost = " << TomlString(m.rates_host)
    << "\n\n[options]\nparallel = " << o.parallel << "\ncpus_per_task = " << o.cpus_per_task
    << "\ntime = " << TomlString(o.time) << "\npartition = " << TomlString(o.partition)
    << "\naccount = " << TomlString(o.account) << "\nextra_sbatch = " << TomlString(o.extra_sbatch)
    << "\nscratch = " << TomlString(o.scratch) << "\nsignal_seconds = " << o.signal_seconds
    << "\ngrace_seconds = " << o.grace_seconds << "\npublish_every = " << o.publish_every << "\n";
  for (const auto& sub : m.submissions)
    s << "\n[[submission]]\nat = " << TomlString(sub.at) << "\narray_job = " << TomlString(sub.array_job)
      << "\nmerge_job = " << TomlString(sub.merge_job) << "\nshards = " << TomlArray(sub.shards) << "\n";
  return s.str();
}

/// Trial keys that have ended (done, or failed unless retried) in a run directory's database.
std::set<std::string> EndedKeys(const fs::path& dir, bool retry_failed) {
  std::set<std::string> out;
  if (!fs::exists(dir)) return out;
  try {
    RunDir rd = RunDir::OpenReadOnly(dir);
    const auto rows = rd.db()
                          .Query(
                              "SELECT key, status, coalesce(trajectory, ''), coalesce(trajectory_rows, -1) "
                              "FROM trials WHERE status != 'pending'")
                          .rows;
    for (const auto& r : rows) {
      if (*r[1] == "failed" && retry_failed) continue;
      // A done trial whose file is missing or short is run again (merge leaves it out).
      if (*r[1] == "done" && !RunDir::SoundTrajectory(dir, *r[2], std::stoll(*r[3]))) continue;
      out.insert(*r[0]);
    }
  } catch (const RunDirError&) {
    // Not (yet) a run directory: nothing ended there.
  }
  return out;
}

/// The table a first submission splits its shards by: --rates FILE, else this machine's
/// calibration when there is one, else the nominal rates.
SplitRates FirstSplitRates(const std::string& rates_file) {
  if (!rates_file.empty()) return LoadSplitRates(fs::absolute(rates_file));
  const RateTable local = LocalRates();  // measured at this model version, or nominal
  if (!local.Calibrated() || local.rates.empty()) return {};
  return LoadSplitRates(local.source);
}

/// A resubmission's table: the first submission's (its copy `copy`); a --rates FILE given again
/// must be that table.
SplitRates KeptSplitRates(const SlurmManifest& old, const fs::path& copy, const std::string& rates_file) {
  SplitRates kept;
  if (old.rates_fingerprint != "nominal") {
    kept = LoadSplitRates(copy);
    if (kept.fingerprint != old.rates_fingerprint)
      throw BadInput(copy.string() + " has fingerprint " + kept.fingerprint + ", but the cluster run's shards were " +
                     "split by the table of fingerprint " + old.rates_fingerprint + " (manifest.toml): restore it");
  }
  if (!rates_file.empty()) {
    const SplitRates given = LoadSplitRates(rates_file);
    if (given.fingerprint != kept.fingerprint)
      throw BadInput("the cluster run's shards were split by " + SplitRatesText(kept) + "; --rates " + rates_file +
                     " is another table (fingerprint " + given.fingerprint +
                     "): with it trials would move between shards, so a resubmission keeps the first table");
  }
  return kept;
}

}  // namespace

fs::path ShardDir(const fs::path& dir, int index) { return dir / "shards" / std::to_string(index); }

int ChooseTaskCount(const std::vector<Trial>& trials, const StudySettings& study, const SlurmRequest& r,
                    const RateTable& rates) {
  double total = 0;
  for (const auto& t : trials) total += EstimatedSeconds(t, study, rates);
  const double per_task = TimeLimitSeconds(r.time).value_or(7200.0) * 0.5 * std::max(1, r.cpus_per_task);
  const double want = std::ceil(total / per_task);
  const double cap = std::min<double>(static_cast<double>(trials.size()), kMaxArrayTasks);
  return static_cast<int>(std::max(1.0, std::min(want, cap)));
}

std::string ArrayScript(const SlurmRequest& r, const std::string& study, int tasks, const std::vector<int>& shards,
                        const fs::path& rates_file) {
  const fs::path dir = fs::absolute(r.out);
  std::ostringstream s;
  s << "#!/bin/sh\n"
    << "# homeo slurm: study \"" << study << "\", " << tasks << " shards; array task I runs shard I of " << tasks
    << "\n# in node-local scratch and publishes it into " << dir.string() << "/shards/I (docs/cluster.md).\n"
    << "#SBATCH --job-name=homeo-" << study << "\n"
    << "#SBATCH --array=" << ArraySpec(r, shards) << "\n"
    << "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=" << r.cpus_per_task << "\n";
  if (!r.time.empty()) s << "#SBATCH --time=" << r.time << "\n";
  s << "#SBATCH --output=" << (dir / kSlurmDir / kLogs).string() << "/%A_%a.out\n"
    << "#SBATCH --open-mode=append\n"
    << "#SBATCH --signal=B:TERM@" << r.signal_seconds << "\n"
    << CommonHeader(r)
    << "# SIGTERM (the time limit near, scancel, pre-emption): homeo starts no new trial, gives the\n"
    << "# running ones --grace seconds, publishes what is done and exits; the shard resumes later.\n"
    << "exec " << ShQuote(r.homeo) << " run " << ShQuote((dir / kSlurmDir / kSpec).string())
    << " --shard \"$SLURM_ARRAY_TASK_ID/" << tasks << "\""
    << (rates_file.empty() ? std::string() : " --rates " + ShQuote(rates_file.string())) << " --out "
    << ShQuote((dir / "shards").string() + "/")
    << "\"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\" --scratch " << ShQuote(r.scratch)
    << " --grace " << r.grace_seconds << " --publish-every " << r.publish_every << " --max-trials " << kMaxPlan
    << (r.retry_failed ? " --retry-failed" : "") << "\n";
  return s.str();
}

std::string MergeScript(const SlurmRequest& r, const std::string& study) {
  const fs::path dir = fs::absolute(r.out);
  std::ostringstream s;
  s << "#!/bin/sh\n"
    << "# homeo slurm: merges the shards of study \"" << study << "\" into " << dir.string()
    << " after the array\n# (submitted with --dependency=afterany on it: it runs however the tasks ended).\n"
    << "#SBATCH --job-name=homeo-" << study << "-merge\n"
    << "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n"
    << "#SBATCH --output=" << (dir / kSlurmDir / kLogs).string() << "/merge_%j.out\n"
    << CommonHeader(r) << "exec " << ShQuote(r.homeo) << " merge " << ShQuote(dir.string()) << "\n";
  return s.str();
}

std::optional<SlurmManifest> ReadSlurmManifest(const fs::path& dir) {
  const fs::path p = dir / kSlurmDir / kManifest;
  if (!fs::exists(p)) return std::nullopt;
  toml::table t;
  try {
    t = toml::parse_file(p.string());
  } catch (const toml::parse_error& e) {
    throw BadInput(p.string() + ": " + std::string(e.description()));
  }
  SlurmManifest m;
  m.study = t["study"].value_or(std::string());
  m.spec_hash = t["spec_hash"].value_or(std::string());
  m.model_version = t["model_version"].value_or(std::string());
  m.key_version = static_cast<int>(t["key_version"].value_or(std::int64_t{1}));
  m.tasks = static_cast<int>(t["tasks"].value_or(std::int64_t{0}));
  auto rates = t["rates"];  // absent in a manifest of before rates were recorded: nominal
  m.rates_fingerprint = rates["fingerprint"].value_or(std::string("nominal"));
  m.rates_source = rates["source"].value_or(std::string());
  m.rates_measured = rates["measured"].value_or(std::string());
  m.rates_host = rates["host"].value_or(std::string());
  if (auto a = t["trials"].as_array())
    for (const auto& v : *a) m.trials.push_back(v.value_or(std::int64_t{0}));
  if (m.tasks < 1 || static_cast<int>(m.trials.size()) != m.tasks)
    throw BadInput(p.string() + ": not a homeo slurm manifest (tasks and trials do not agree)");
  SlurmRequest& o = m.options;
  auto opt = t["options"];
  o.parallel = static_cast<int>(opt["parallel"].value_or(std::int64_t{0}));
  o.cpus_per_task = static_cast<int>(opt["cpus_per_task"].value_or(std::int64_t{1}));
  o.time = opt["time"].value_or(std::string());
  o.partition = opt["partition"].value_or(std::string());
  o.account = opt["account"].value_or(std::string());
  o.extra_sbatch = opt["extra_sbatch"].value_or(std::string());
  o.scratch = opt["scratch"].value_or(std::string("auto"));
  o.signal_seconds = static_cast<int>(opt["signal_seconds"].value_or(std::int64_t{300}));
  o.grace_seconds = opt["grace_seconds"].value_or(120.0);
  o.publish_every = opt["publish_every"].value_or(300.0);
  if (auto subs = t["submission"].as_array())
    for (const auto& e : *subs) {
      const toml::table* st = e.as_table();
      if (!st) continue;
      SlurmSubmission sub;
      sub.at = (*st)["at"].value_or(std::string());
      sub.array_job = (*st)["array_job"].value_or(std::string());
      sub.merge_job = (*st)["merge_job"].value_or(std::string());
      if (auto a = (*st)["shards"].as_array())
        for (const auto& v : *a) sub.shards.push_back(static_cast<int>(v.value_or(std::int64_t{0})));
      m.submissions.push_back(std::move(sub));
    }
  return m;
}

std::vector<ShardProgress> ReadShardProgress(const fs::path& dir, const SlurmManifest& m) {
  std::vector<ShardProgress> out;
  for (int i = 0; i < m.tasks; ++i) {
    ShardProgress p;
    p.index = i;
    p.trials = m.trials[static_cast<std::size_t>(i)];
    const fs::path sd = ShardDir(dir, i);
    try {
      RunDir rd = RunDir::OpenReadOnly(sd);
      p.counts = rd.db().Counts();
      p.started = true;
      const auto when = fs::last_write_time(rd.Results());
      const auto sys = std::chrono::time_point_cast<std::chrono::system_clock::duration>(
          when - fs::file_time_type::clock::now() + std::chrono::system_clock::now());
      const std::time_t tt = std::chrono::system_clock::to_time_t(sys);
      std::tm tm{};
      gmtime_r(&tt, &tm);
      std::ostringstream o;
      o << std::put_time(&tm, "%Y-%m-%d %H:%M:%SZ");
      p.updated = o.str();
    } catch (const RunDirError&) {
      // not started yet
    }
    out.push_back(p);
  }
  return out;
}

SlurmResult SubmitSlurm(const SlurmRequest& req) {
  SlurmRequest r = req;
  r.out = fs::absolute(req.out);
  const fs::path sdir = r.out / kSlurmDir;
  const std::optional<SlurmManifest> old = ReadSlurmManifest(r.out);
  if (r.cpus_per_task < 1) throw BadInput("--cpus-per-task must be at least 1");
  if (r.parallel < 0) throw BadInput("--parallel must be >= 0");
  if (r.tasks < 0 || r.tasks > kMaxArrayTasks)
    throw BadInput("--tasks must be between 1 and " + std::to_string(kMaxArrayTasks) +
                   " (Slurm's MaxArraySize default 1001 allows array indices 0 to 1000)");
  if (!r.time.empty() && !TimeLimitSeconds(r.time))
    throw BadInput("--time \"" + r.time + "\" is not a Slurm time (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS)");
  for (const auto& w : SplitWords(r.extra_sbatch))
    if (w[0] != '-') throw BadInput("--extra-sbatch: \"" + w + "\" is not an sbatch option (they start with -)");
  if (r.signal_seconds < 0) throw BadInput("--signal-seconds must be >= 0");
  // #SBATCH lines are split at white space and end at '#'; '%' starts a file name pattern.
  if (r.out.string().find_first_of(" \t\n#%'\"\\") != std::string::npos)
    throw BadInput("--out " + r.out.string() +
                   ": a cluster run's directory may not contain white space, #, %, quotes or backslashes (sbatch "
                   "reads its log path from the script)");
  for (const auto& [name, value] : {std::pair<const char*, const std::string*>{"--partition", &r.partition},
                                    {"--account", &r.account},
                                    {"--time", &r.time}})
    if (value->find_first_of(" \t\n#'\"\\") != std::string::npos)
      throw BadInput(std::string(name) + " \"" + *value + "\" may not contain white space, # or quotes");
  if (r.extra_sbatch.find_first_of("\n#") != std::string::npos)
    throw BadInput("--extra-sbatch may not contain newlines or #");

  // The spec: frozen in DIR/slurm/study.toml at the first submission.
  std::string spec_path = req.spec_path;
  if (r.resubmit) {
    if (!old)
      throw BadInput(r.out.string() + " holds no cluster run (no " + (sdir / kManifest).string() +
                     "): submit it first, without --resubmit");
    if (!spec_path.empty()) {
      const Spec given = ParseSpecFile(spec_path);
      if (given.hash != old->spec_hash)
        throw BadInput(spec_path + " is not the spec this cluster run was submitted with (" + (sdir / kSpec).string() +
                       ", spec " + old->spec_hash + "): resubmission runs the same " +
                       "spec; submit a changed spec into another --out");
    }
    spec_path = (sdir / kSpec).string();
  } else {
    if (old)
      throw BadInput(r.out.string() + " already holds a cluster run of study \"" + old->study +
                     "\": resubmit what is missing with --resubmit, or give another --out");
    if (spec_path.empty()) throw BadInput("homeo slurm needs a SPEC (or --resubmit)");
  }
  Plan plan = PlanStudy(spec_path, kMaxPlan);
  if (plan.trials.empty()) throw BadInput(spec_path + " expands to no trials");

  SlurmResult res;
  res.dir = r.out;
  SlurmManifest& m = res.manifest;
  if (old) {
    m = *old;
    if (req.tasks > 0 && req.tasks != old->tasks)
      throw BadInput("the cluster run has " + std::to_string(old->tasks) + " shards; --tasks cannot change them");
    r.tasks = old->tasks;
    if (m.model_version != ModelVersion())
      throw BadInput("the cluster run was submitted by a homeo of model version " + m.model_version + "; this is " +
                     ModelVersion() + ": its trials would differ, so it cannot be continued with this homeo");
    if (m.key_version != kKeyVersion)
      throw BadInput("the cluster run was submitted by a homeo of version-" + std::to_string(m.key_version) +
                     " trial keys; this one makes version-" + std::to_string(kKeyVersion) +
                     " keys, and its shards would be split by them: merge what finished (homeo merge " +
                     r.out.string() + ") and submit the spec again into another --out");
    res.split = KeptSplitRates(*old, sdir / kRates, req.rates_file);
  } else {
    res.split = FirstSplitRates(req.rates_file);
  }
  // The printed core-hours and the default task count: the split's calibration, else this machine's.
  const RateTable estimate = res.split.Nominal() ? LocalRates() : res.split.table;
  if (!old) {
    m.study = plan.spec.study.name;
    m.spec_hash = plan.spec.hash;
    m.model_version = ModelVersion();
    m.key_version = kKeyVersion;
    m.rates_fingerprint = res.split.fingerprint;
    if (!res.split.Nominal()) {
      m.rates_source = res.split.table.source;
      m.rates_measured = res.split.table.measured;
      m.rates_host = res.split.table.host;
    }
    r.tasks = r.tasks > 0 ? std::min<int>(r.tasks, static_cast<int>(plan.trials.size()))
                          : ChooseTaskCount(plan.trials, plan.spec.study, r, estimate);
    m.tasks = r.tasks;
  }
  const std::vector<int> of = AssignShards(plan.trials, plan.spec.study, r.tasks, res.split.table);
  std::vector<std::vector<std::string>> keys(static_cast<std::size_t>(r.tasks));
  for (std::size_t i = 0; i < plan.trials.size(); ++i) {
    keys[static_cast<std::size_t>(of[i])].push_back(plan.trials[i].key);
    res.core_hours += EstimatedSeconds(plan.trials[i], plan.spec.study, estimate) / 3600.0;
  }
  m.trials.clear();
  for (const auto& k : keys) m.trials.push_back(static_cast<std::int64_t>(k.size()));
  m.options = r;

  // Which shards to submit: all, or those with a trial that has not ended (in the merged
  // directory or the shard's own).
  std::vector<int> todo;
  if (!r.resubmit) {
    for (int i = 0; i < r.tasks; ++i) todo.push_back(i);
  } else {
    const std::set<std::string> merged = EndedKeys(r.out, r.retry_failed);
    for (int i = 0; i < r.tasks; ++i) {
      const std::set<std::string> mine = EndedKeys(ShardDir(r.out, i), r.retry_failed);
      for (const auto& k : keys[static_cast<std::size_t>(i)])
        if (!merged.count(k) && !mine.count(k)) {
          todo.push_back(i);
          break;
        }
    }
  }
  res.submission.shards = todo;
  if (!res.split.Nominal()) res.rates_copy = sdir / kRates;
  res.array_script = ArrayScript(r, m.study, r.tasks, todo.empty() ? std::vector<int>{0} : todo, res.rates_copy);
  res.merge_script = MergeScript(r, m.study);
  const std::vector<std::string> array_cmd = {r.sbatch, "--parsable", "--array=" + ArraySpec(r, todo),
                                              (sdir / kArrayScript).string()};
  std::vector<std::string> merge_cmd = {r.sbatch, "--parsable", "--dependency=afterany:ARRAY_JOB",
                                        (sdir / kMergeScript).string()};
  res.array_command = CommandLine(array_cmd);
  res.merge_command = CommandLine(merge_cmd);
  if (r.dry_run || todo.empty()) return res;

  // Earlier jobs of this directory must have left the queue: two tasks on one shard would race.
  if (old) {
    std::vector<std::string> ids;
    for (const auto& s : old->submissions)
      for (const auto& id : {s.array_job, s.merge_job})
        if (!id.empty()) ids.push_back(id);
    for (const auto& id : ids) {
      const std::vector<std::string> cmd = {r.squeue, "--noheader", "--format=%i %T", "--jobs=" + id};
      const Ran ran = RunProgram(cmd);
      // A job Slurm has forgotten (after MinJobAge) is "Invalid job id": gone. Any other
      // failure means we cannot tell, and a resubmission could race a running task.
      if (ran.code != 0 && ran.err.find("Invalid job id") == std::string::npos)
        throw SlurmError(CommandLine(cmd) + " failed (exit " + std::to_string(ran.code) + "): " + ran.err +
                         "; cannot tell whether earlier jobs still run, so nothing was resubmitted");
      if (ran.code == 0 && ran.out.find_first_not_of(" \n") != std::string::npos)
        throw BadInput("jobs of this cluster run are still queued or running:\n" + ran.out +
                       "wait for them (squeue --jobs=" + id + ") or cancel them (scancel " + id +
                       ") before resubmitting");
    }
  }

  // Write DIR/slurm/ and submit.
  RunDir::OpenAsTarget(r.out);  // refuses someone else's directory; creates it
  fs::create_directories(sdir / kLogs);
  fs::create_directories(r.out / "shards");
  if (!old) WriteFileAtomic(sdir / kSpec, plan.spec.text);
  if (!old && !res.split.Nominal()) WriteFileAtomic(sdir / kRates, res.split.text);
  WriteFileAtomic(sdir / kArrayScript, res.array_script, true);
  WriteFileAtomic(sdir / kMergeScript, res.merge_script, true);
  res.submission.at = UtcNow();
  res.submission.array_job = Submit(array_cmd);
  m.submissions.push_back(res.submission);
  WriteFileAtomic(sdir / kManifest, ManifestText(m));
  merge_cmd[2] = "--dependency=afterany:" + res.submission.array_job;
  res.merge_command = CommandLine(merge_cmd);
  res.submission.merge_job = Submit(merge_cmd);
  m.submissions.back() = res.submission;
  WriteFileAtomic(sdir / kManifest, ManifestText(m));
  return res;
}

}  // namespace homeo::engine
