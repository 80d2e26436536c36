#pragma once
#include <string>

namespace homeo::engine {

/// `homeo bench`: controller-step and whole-trial throughput, printed as a table.
/// `seconds` is the measuring time per row; `filter` selects rows whose name contains it.
int RunBench(double seconds, const std::string& filter);

/// `homeo bench --calibrate`: measures one trial's control steps per second on one thread, with
/// recording as a study does it, for every robot × controller × model kind, and the parallel
/// efficiency of all cores; stores them at `path` (docs/performance.md "Cost estimates").
int RunCalibrate(double seconds, const std::string& path);

}  // namespace homeo::engine
