#pragma once
// The report as a document: figures with their files, tables as cells, provenance. `homeo
// report` builds one ReportDocument from a run directory and renders it twice, to Markdown and
// to HTML; the renderers do all the escaping, so text from the spec is plain text here.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace homeo::engine {

/// A table: a header and rows of text cells (plain text; renderers escape it).
struct DocTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// One SVG panel of a figure.
struct DocPanel {
  std::string file;   ///< relative to the plots directory
  std::string title;  ///< alt text / caption of the panel
};

struct DocFigure {
  std::string title;
  std::string error;  ///< why it was not drawn (then no panels)
  std::vector<DocPanel> panels;
  std::string caption;
  std::string data;  ///< its data file, relative to the plots directory
  DocTable table;    ///< an optional table under the figure (empty header: none)
};

struct ReportDocument {
  std::string title, description;
  std::int64_t trials = 0, done = 0, failed = 0, pending = 0;
  double duration = 0, warmup = 0;
  std::string trial_note;  ///< replaces the "Each trial: … s simulated" line when set (learning runs)
  std::int64_t repetitions = 0;
  DocTable claims;                ///< the study's claims as `homeo check` prints them (empty header: none)
  std::size_t claims_passed = 0;  ///< rows of `claims` that passed
  std::vector<DocFigure> figures;
  DocTable points;               ///< every parameter point (mean ± CI as text)
  std::size_t points_shown = 0;  ///< rows of `points` the pages show (all are in points.csv)
  std::string spec_text;
  std::vector<std::pair<std::string, std::string>> provenance;
};

/// report.md: headings, images, tables (GitHub Markdown; spec text escaped).
std::string RenderMarkdown(const ReportDocument& doc);
/// index.html: one self-contained page that marks how many of its images loaded.
std::string RenderHtml(const ReportDocument& doc);

/// The document's outline: headings, images, table headers and provenance keys, one a line, as
/// they appear in report.md (the golden structure of the report tests).
std::string RenderOutline(const ReportDocument& doc);

/// Text made safe for HTML element content and attribute values.
std::string HtmlEscape(const std::string& s);
/// Text made safe for Markdown: HTML's special characters as entities, pipes, brackets,
/// emphasis and code marks escaped, no newlines.
std::string MarkdownEscape(const std::string& s);

}  // namespace homeo::engine
