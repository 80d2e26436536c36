// report.md from the report document.

#include <sstream>

#include "homeo/report/document.h"

namespace homeo::engine {

// Markdown passes raw HTML through, so HTML's special characters become entities too.
std::string MarkdownEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '|' || c == '[' || c == ']' || c == '*' || c == '_' || c == '`')
      o += std::string("\\") + c;
    else if (c == '&')
      o += "&amp;";
    else if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '\n')
      o += ' ';
    else
      o += c;
  }
  return o;
}

namespace {

void Table(std::ostream& o, const DocTable& t, std::size_t rows) {
  o << "|";
  for (const auto& h : t.header) o << " " << MarkdownEscape(h) << " |";
  o << "\n|";
  for (std::size_t i = 0; i < t.header.size(); ++i) o << "---|";
  o << "\n";
  for (std::size_t r = 0; r < rows && r < t.rows.size(); ++r) {
    o << "|";
    for (const auto& c : t.rows[r]) o << " " << MarkdownEscape(c) << " |";
    o << "\n";
  }
}

}  // namespace

std::string RenderMarkdown(const ReportDocument& doc) {
  const auto Md = MarkdownEscape;
  std::ostringstream md;
  md << "# " << Md(doc.title) << "\n\n";
  if (!doc.description.empty()) md << Md(doc.description) << "\n\n";
  md << "## Trials\n\n| trials | done | failed | pending |\n|---|---|---|---|\n| " << doc.trials << " | " << doc.done
     << " | " << doc.failed << " | " << doc.pending << " |\n\n";
  if (!doc.trial_note.empty())
    md << Md(doc.trial_note) << "\n\n";
  else
    md << "Each trial: " << doc.duration << " s simulated, the first " << doc.warmup << " s excluded from the metrics; "
       << doc.repetitions << " repetitions per parameter point.\n\n";
  if (!doc.claims.header.empty()) {
    md << "## Claims\n\n"
       << doc.claims_passed << " of " << doc.claims.rows.size()
       << " claims passed (`homeo check`; mean, ρ or difference with its 95 % confidence interval).\n\n";
    Table(md, doc.claims, doc.claims.rows.size());
    md << "\n";
  }
  md << "## Plots\n\n";
  for (std::size_t i = 0; i < doc.figures.size(); ++i) {
    const auto& f = doc.figures[i];
    md << "### " << i + 1 << ". " << Md(f.title) << "\n\n";
    if (!f.error.empty()) {
      md << "Not drawn: " << Md(f.error) << "\n\n";
      continue;
    }
    for (const auto& p : f.panels) md << "![" << Md(p.title) << "](plots/" << p.file << ")\n";
    md << "\n" << Md(f.caption);
    if (!f.data.empty()) md << " Data: [" << Md(f.data) << "](plots/" << f.data << ").";
    md << "\n\n";
    if (!f.table.header.empty()) {
      Table(md, f.table, f.table.rows.size());
      md << "\n";
    }
  }
  const std::size_t n = doc.points.rows.size(), shown = doc.points_shown;
  md << "## Parameter points\n\n";
  md << n << " points (mean ± 95 % confidence interval over the done repetitions)"
     << (shown < n ? "; the first " + std::to_string(shown) + " shown" : "")
     << "; all in [points.csv](points.csv).\n\n";
  Table(md, doc.points, shown);
  md << "\n## Provenance\n\n";
  for (const auto& [k, v] : doc.provenance) md << "- " << k << ": " << Md(v) << "\n";
  return md.str();
}

std::string RenderOutline(const ReportDocument& doc) {
  const auto Md = MarkdownEscape;
  auto header = [&](const DocTable& t) {
    std::string o = "|";
    for (const auto& h : t.header) o += " " + Md(h) + " |";
    return o + "\n";
  };
  std::string o = "# " + Md(doc.title) + "\n## Trials\n| trials | done | failed | pending |\n";
  if (!doc.claims.header.empty()) o += "## Claims\n" + header(doc.claims);
  o += "## Plots\n";
  for (std::size_t i = 0; i < doc.figures.size(); ++i) {
    const auto& f = doc.figures[i];
    o += "### " + std::to_string(i + 1) + ". " + Md(f.title) + "\n";
    if (!f.error.empty()) continue;
    for (const auto& p : f.panels) o += "![" + Md(p.title) + "](plots/" + p.file + ")\n";
    if (!f.table.header.empty()) o += header(f.table);
  }
  o += "## Parameter points\n" + header(doc.points) + "## Provenance\n";
  for (const auto& kv : doc.provenance) o += "- " + kv.first + "\n";
  return o;
}

}  // namespace homeo::engine
