// index.html from the report document.

#include <sstream>

#include "homeo/report/document.h"

namespace homeo::engine {

std::string HtmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '\'':
        o += "&#39;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

namespace {

void Table(std::ostream& h, const DocTable& t, std::size_t rows) {
  h << "<table>\n<tr>";
  for (const auto& c : t.header) h << "<th>" << HtmlEscape(c) << "</th>";
  h << "</tr>\n";
  for (std::size_t r = 0; r < rows && r < t.rows.size(); ++r) {
    h << "<tr>";
    for (const auto& c : t.rows[r]) h << "<td>" << HtmlEscape(c) << "</td>";
    h << "</tr>\n";
  }
  h << "</table>\n";
}

}  // namespace

std::string RenderHtml(const ReportDocument& doc) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << HtmlEscape(doc.title)
    << " — homeo report</title>\n<style>\n"
       "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\n"
       "table{border-collapse:collapse;margin:1em 0;font-size:90%}th,td{border:1px solid #ccc;padding:2px "
       "6px;text-align:left}\n"
       "th{background:#f0f0f0}figure{margin:1.5em 0}img{max-width:100%;border:1px solid #ddd}\n"
       "figcaption{font-size:90%;color:#444}.error{color:#a00}pre{background:#f7f7f7;padding:1em;overflow:auto}\n"
       "footer{margin-top:3em;font-size:85%;color:#555;border-top:1px solid #ccc}#broken{display:none;color:#a00}\n"
       "</style>\n</head>\n<body>\n";
  h << "<h1>" << HtmlEscape(doc.title) << "</h1>\n";
  h << "<p id=\"broken\">Some plots did not load.</p>\n";
  if (!doc.description.empty()) h << "<p>" << HtmlEscape(doc.description) << "</p>\n";
  h << "<section "
       "id=\"trials\">\n<h2>Trials</h2>\n<table><tr><th>trials</th><th>done</th><th>failed</th><th>pending</th></tr>"
    << "<tr><td>" << doc.trials << "</td><td>" << doc.done << "</td><td>" << doc.failed << "</td><td>" << doc.pending
    << "</td></tr></table>\n<p>";
  if (!doc.trial_note.empty())
    h << HtmlEscape(doc.trial_note);
  else
    h << "Each trial: " << doc.duration << " s simulated, the first " << doc.warmup << " s excluded from the metrics; "
      << doc.repetitions << " repetitions per parameter point.";
  h << "</p>\n</section>\n";
  if (!doc.claims.header.empty()) {
    h << "<section id=\"claims\">\n<h2>Claims</h2>\n<p>" << doc.claims_passed << " of " << doc.claims.rows.size()
      << " claims passed (<code>homeo check</code>; mean, ρ or difference with its 95 % confidence interval).</p>\n";
    Table(h, doc.claims, doc.claims.rows.size());
    h << "</section>\n";
  }
  h << "<section id=\"plots\">\n<h2>Plots</h2>\n";
  for (std::size_t i = 0; i < doc.figures.size(); ++i) {
    const auto& f = doc.figures[i];
    h << "<figure id=\"plot-" << i + 1 << "\">\n<h3>" << i + 1 << ". " << HtmlEscape(f.title) << "</h3>\n";
    if (!f.error.empty()) {
      h << "<p class=\"error\">Not drawn: " << HtmlEscape(f.error) << "</p>\n</figure>\n";
      continue;
    }
    for (const auto& p : f.panels)
      h << "<img src=\"plots/" << HtmlEscape(p.file) << "\" alt=\"" << HtmlEscape(p.title) << "\">\n";
    h << "<figcaption>" << HtmlEscape(f.caption);
    if (!f.data.empty()) h << " Data: <a href=\"plots/" << HtmlEscape(f.data) << "\">" << HtmlEscape(f.data) << "</a>.";
    h << "</figcaption>\n";
    if (!f.table.header.empty()) Table(h, f.table, f.table.rows.size());
    h << "</figure>\n";
  }
  const std::size_t n = doc.points.rows.size(), shown = doc.points_shown;
  h << "</section>\n<section id=\"points\">\n<h2>Parameter points</h2>\n<p>" << n
    << " points (mean ± 95 % confidence interval over the done repetitions)"
    << (shown < n ? "; the first " + std::to_string(shown) + " shown" : "")
    << "; all in <a href=\"points.csv\">points.csv</a>.</p>\n";
  Table(h, doc.points, shown);
  h << "</section>\n<section id=\"spec\">\n<h2>Spec</h2>\n<pre>" << HtmlEscape(doc.spec_text) << "</pre>\n</section>\n";
  h << "<footer id=\"provenance\">\n<h2>Provenance</h2>\n<ul>\n";
  for (const auto& [k, v] : doc.provenance) h << "<li>" << HtmlEscape(k) << ": " << HtmlEscape(v) << "</li>\n";
  h << "</ul>\n</footer>\n";
  // Marks the page with how many images loaded (data-images-loaded / -broken) and shows a
  // warning if any did not: what a reader sees and what the browser test checks.
  h << "<script>\nwindow.addEventListener('load', function () {\n"
       "  var imgs = document.images, ok = 0, bad = 0;\n"
       "  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; else bad++; "
       "}\n"
       "  document.body.setAttribute('data-images-loaded', ok);\n"
       "  document.body.setAttribute('data-images-broken', bad);\n"
       "  if (bad) document.getElementById('broken').style.display = 'block';\n"
       "});\n</script>\n</body>\n</html>\n";
  return h.str();
}

}  // namespace homeo::engine
