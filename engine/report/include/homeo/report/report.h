#pragma once
// `homeo report DIR`: index.html and report.md with tables and SVG plots of a run directory.
// Plots are declared in the spec ([[report.plot]]) or chosen from what the study varies (the
// thesis's figures); each is drawn by gnuplot from a data file written next to it.

#include <string>
#include <vector>

#include <filesystem>

#include "homeo/report/claims.h"
#include "homeo/report/document.h"
#include "homeo/spec/spec.h"

namespace homeo::engine {

struct ReportOptions {
  std::string dir;
  std::string out;                  ///< default DIR/report
  std::string gnuplot = "gnuplot";  ///< the gnuplot executable
};

/// Receives the report's progress.
class ReportObserver {
 public:
  virtual ~ReportObserver() = default;
  /// Plot `index` of `count` is being drawn.
  virtual void Plot(int /*index*/, int /*count*/, const PlotSpec&) {}
  /// Plot `index` could not be drawn (`fatal`: a declared plot that had data; the page says why).
  virtual void Problem(int /*index*/, const std::string& /*title*/, const std::string& /*why*/, bool /*fatal*/) {}
};

/// What a report run wrote.
struct ReportSummary {
  std::filesystem::path index, markdown;
  std::size_t figures = 0, drawn = 0;
  int bad = 0;                      ///< declared plots that could not be drawn
  std::string gnuplot_error;        ///< gnuplot could not run at all (the pages are written regardless)
  std::vector<ClaimResult> claims;  ///< the spec's claims, evaluated (their SQL failing: bad input, exit 2)
  ReportDocument document;          ///< what the pages show
};

/// The default plots for a study whose done trials vary `varying` parameters and include these
/// robot kinds (thesis Figs 3.2, 3.6, 4.3-4.10 where the parameters exist).
std::vector<PlotSpec> DefaultPlots(const std::vector<std::string>& varying, const std::vector<std::string>& robot_kinds,
                                   const std::vector<std::string>& metrics);

/// `homeo report`: writes OUT/index.html, OUT/report.md and OUT/plots/. Throws RunDirError or
/// BadInput (the stored spec does not parse), data::QueryError (a plot's SQL), and other
/// errors (data::StorageError, filesystem errors) when the report cannot be written.
ReportSummary WriteReport(const ReportOptions& opt, ReportObserver& observer);

}  // namespace homeo::engine
