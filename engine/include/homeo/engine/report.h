#pragma once
// `homeo report DIR`: index.html and report.md with tables and SVG plots of a run directory.
// Plots are declared in the spec ([[report.plot]]) or chosen from what the study varies (the
// thesis's figures); each is drawn by gnuplot from a data file written next to it.

#include <string>
#include <vector>

#include "homeo/engine/spec.h"

namespace homeo::engine {

struct ReportOptions {
  std::string dir;
  std::string out;                  ///< default DIR/report
  std::string gnuplot = "gnuplot";  ///< the gnuplot executable
  bool quiet = false;
};

/// The default plots for a study whose done trials vary `varying` parameters and include these
/// robot kinds (thesis Figs 3.2, 3.6, 4.3-4.10 where the parameters exist).
std::vector<PlotSpec> DefaultPlots(const std::vector<std::string>& varying,
                                   const std::vector<std::string>& robot_kinds,
                                   const std::vector<std::string>& metrics);

/// Text made safe for HTML element content and attribute values.
std::string HtmlEscape(const std::string& s);

/// `homeo report`; returns the exit code.
int RunReport(const ReportOptions& opt);

}  // namespace homeo::engine
