#pragma once
#include <string>

namespace homeo::engine {

/// `homeo bench`: controller-step and whole-trial throughput, printed as a table.
/// `seconds` is the measuring time per row; `filter` selects rows whose name contains it.
int RunBench(double seconds, const std::string& filter);

}  // namespace homeo::engine
