// The layering of the libraries (docs/architecture.md): every #include "homeo/<lib>/..." of a
// library names a library below it, and no header includes itself through others.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kRoot = HOMEO_SOURCE_DIR;

/// Library → its folder and the libraries it may include (directly). The data path runs
/// top to bottom: basics, then kinds → spec → run → report → cli.
struct Lib {
  std::string name;
  fs::path dir;
  std::set<std::string> may_use;
};
const std::vector<Lib> kLibs = {
    {"core", "core", {}},
    {"analysis", "analysis", {"core"}},
    {"robots", "robots", {"core"}},
    {"learners", "learners", {"core"}},
    {"data", "data", {"core"}},
    {"kinds", "engine/kinds", {"core", "robots", "learners", "analysis"}},
    {"spec", "engine/spec", {"core", "kinds"}},
    {"run", "engine/run", {"core", "kinds", "spec", "data", "robots", "learners", "analysis"}},
    {"report", "engine/report", {"core", "kinds", "spec", "run", "data", "robots", "analysis"}},
    {"cluster", "engine/cluster", {"core", "kinds", "spec", "run", "data", "robots", "learners", "analysis"}},
    {"cli",
     "engine/cli",
     {"core", "kinds", "spec", "run", "report", "cluster", "data", "robots", "learners", "analysis"}},
};

/// The "lib/path" of every #include "homeo/lib/path" line of a file.
std::vector<std::string> Includes(const fs::path& file) {
  std::vector<std::string> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    const auto hash = line.find_first_not_of(" \t");
    if (hash == std::string::npos || line[hash] != '#' || line.find("include", hash) == std::string::npos) continue;
    const auto q = line.find("\"homeo/");
    if (q == std::string::npos) continue;
    const auto end = line.find('"', q + 1);
    if (end != std::string::npos) out.push_back(line.substr(q + 7, end - q - 7));
  }
  return out;
}

bool IsSource(const fs::path& p) { return p.extension() == ".h" || p.extension() == ".cc"; }

}  // namespace

TEST(Layering, EveryLibraryIncludesOnlyLibrariesBelowIt) {
  std::set<std::string> known;
  for (const auto& l : kLibs) known.insert(l.name);
  int files = 0;
  for (const auto& lib : kLibs) {
    ASSERT_TRUE(fs::is_directory(kRoot / lib.dir)) << lib.dir;
    for (const auto& e : fs::recursive_directory_iterator(kRoot / lib.dir)) {
      if (!e.is_regular_file() || !IsSource(e.path())) continue;
      ++files;
      for (const auto& inc : Includes(e.path())) {
        const std::string used = inc.substr(0, inc.find('/'));
        EXPECT_TRUE(known.count(used)) << e.path() << " includes homeo/" << inc << ": no such library";
        if (used != lib.name) {
          EXPECT_TRUE(lib.may_use.count(used)) << e.path() << " (library " << lib.name << ") includes homeo/" << inc
                                               << ": " << used << " is not below " << lib.name;
        }
      }
    }
  }
  EXPECT_GT(files, 50);
}

TEST(Layering, NoHeaderIncludesItselfThroughOthers) {
  // Every public header by its include name, with the headers it includes.
  std::map<std::string, std::vector<std::string>> graph;
  for (const auto& lib : kLibs)
    for (const auto& e : fs::recursive_directory_iterator(kRoot / lib.dir)) {
      if (!e.is_regular_file() || e.path().extension() != ".h") continue;
      const std::string s = e.path().string();
      const auto at = s.find("/include/homeo/");
      if (at == std::string::npos) continue;
      graph[s.substr(at + std::string("/include/homeo/").size())] = Includes(e.path());
    }
  ASSERT_GT(graph.size(), 30u);
  std::map<std::string, int> state;  // 0 new, 1 on the path, 2 done
  std::vector<std::string> path;
  std::function<void(const std::string&)> visit = [&](const std::string& h) {
    state[h] = 1;
    path.push_back(h);
    for (const auto& next : graph[h]) {
      if (!graph.count(next)) continue;
      if (state[next] == 1) {
        std::string cycle;
        for (const auto& p : path) cycle += p + " -> ";
        ADD_FAILURE() << "include cycle: " << cycle << next;
      } else if (state[next] == 0) {
        visit(next);
      }
    }
    path.pop_back();
    state[h] = 2;
  };
  for (const auto& [h, _] : graph)
    if (state[h] == 0) visit(h);
}
