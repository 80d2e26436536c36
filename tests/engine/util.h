#pragma once
// Helpers of the end-to-end tests: run the homeo binary, read results with the SQLite and HDF5
// C APIs directly (no homeo code on the reading side).

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace homeo_test {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string output;
};

/// Runs `homeo args` (in directory `cwd` if given) and returns its exit code and output.
inline Result Homeo(const std::string& args, const fs::path& cwd = {}) {
  const std::string cmd = (cwd.empty() ? "" : "cd " + cwd.string() + " && ") + HOMEO_BINARY + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("homeo_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

using Rows = std::vector<std::vector<std::string>>;

inline Rows Sql(const fs::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  Rows rows;
  while (sqlite3_step(st) == SQLITE_ROW) {
    std::vector<std::string> r;
    for (int i = 0; i < sqlite3_column_count(st); ++i) {
      if (sqlite3_column_type(st, i) == SQLITE_FLOAT) {  // all 17 digits: comparisons are exact
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g", sqlite3_column_double(st, i));
        r.push_back(buf);
        continue;
      }
      const auto* t = sqlite3_column_text(st, i);
      r.push_back(t ? reinterpret_cast<const char*>(t) : "NULL");
    }
    rows.push_back(r);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return rows;
}

/// A single-number query; -1 when it cannot run yet (e.g. the schema is not created).
inline long Count(const fs::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  long out = -1;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 2000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
      out = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

/// Every dataset of an HDF5 file, as raw doubles, by path (read with the HDF5 C API).
inline std::map<std::string, std::vector<double>> AllDatasets(const fs::path& file) {
  std::map<std::string, std::vector<double>> out;
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  auto visit = [](hid_t obj, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    if (info->type != H5O_TYPE_DATASET) return 0;
    hid_t ds = H5Dopen2(obj, name, H5P_DEFAULT);
    hid_t sp = H5Dget_space(ds);
    const hssize_t n = H5Sget_simple_extent_npoints(sp);
    std::vector<double> v(static_cast<std::size_t>(n));
    if (n > 0) H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(sp);
    H5Dclose(ds);
    (*static_cast<std::map<std::string, std::vector<double>>*>(data))[name] = std::move(v);
    return 0;
  };
  H5Ovisit(f, H5_INDEX_NAME, H5_ITER_NATIVE, visit, &out);
  H5Fclose(f);
  return out;
}

inline std::string StringAttr(const fs::path& file, const char* name) {
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  H5Aread(a, t, s.data());
  H5Tclose(t);
  H5Aclose(a);
  H5Fclose(f);
  return s.c_str();
}

/// Starts `homeo args...` in the background; returns its pid.
inline pid_t Spawn(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = fopen(log.c_str(), "w");
    dup2(fileno(f), 1);
    dup2(fileno(f), 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(HOMEO_BINARY));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(HOMEO_BINARY, argv.data());
    _exit(127);
  }
  return pid;
}

inline int WaitExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

inline std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A learning run's spec run into dir/one on one thread and dir/two on two; both must succeed.
/// Returns the episode rows (trial, episode, return, t_up, steps) of each, for the caller to
/// compare; empty when a run failed (then a test failure is recorded).
inline std::pair<Rows, Rows> EpisodesOnOneAndTwoThreads(const fs::path& spec, const fs::path& dir) {
  const std::string q = "SELECT trial_key, episode, return, t_up, steps FROM episode_rows ORDER BY 1, 2";
  std::pair<Rows, Rows> out;
  for (const auto& [threads, sub] : {std::pair<int, const char*>{1, "one"}, {2, "two"}}) {
    const auto r =
        Homeo("run " + spec.string() + " --threads " + std::to_string(threads) + " --out " + (dir / sub).string());
    EXPECT_EQ(r.code, 0) << r.output;
    if (r.code != 0) return {};
    (threads == 1 ? out.first : out.second) = Sql(dir / sub / "results.sqlite", q);
  }
  return out;
}

}  // namespace homeo_test
