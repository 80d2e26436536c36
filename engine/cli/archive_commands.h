#pragma once
// The archive commands of the homeo command line (docs/reproduction.md "The archive"):
// `homeo archive` keeps a finished study, `homeo verify` re-runs trials of one and compares them
// bit for bit, `homeo reproduction` writes the reproduction pages from the archive.

#include <string>
#include <vector>

namespace homeo::cli {

/// `homeo archive RUN_DIR DEST --spec FILE [--command TEXT] [--machine TEXT]`.
int ArchiveMain(const std::vector<std::string>& args);
/// `homeo verify DIR [--sample N] [--threads N] [--max-seconds S] [-q]`.
int VerifyMain(const std::vector<std::string>& args);
/// `homeo reproduction ROOT [--format md|csv] [--check FILE]`.
int ReproductionMain(const std::vector<std::string>& args);

}  // namespace homeo::cli
