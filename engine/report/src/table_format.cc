#include "homeo/report/table_format.h"

#include "homeo/core/number_text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace homeo::engine {
namespace {

std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

}  // namespace

std::string Join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

std::string QuoteIdent(const std::string& name) {
  std::string out = "\"";
  for (char c : name) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string ShortNumber(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

bool IsOutputFormat(const std::string& format) { return format == "table" || format == "csv" || format == "json"; }

std::string JsonString(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\r':
        o += "\\r";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += static_cast<char>(c);
        }
    }
  }
  return o + "\"";
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  return ShortestText(v);
}

void PrintTable(const data::ResultsDb::Table& t, const std::string& format, std::ostream& out) {
  if (format == "csv") {
    for (std::size_t i = 0; i < t.columns.size(); ++i) out << (i ? "," : "") << Csv(t.columns[i]);
    out << "\n";
    for (const auto& r : t.rows) {
      for (std::size_t i = 0; i < r.size(); ++i) out << (i ? "," : "") << (r[i] ? Csv(*r[i]) : "");
      out << "\n";
    }
  } else if (format == "json") {
    out << "[";
    for (std::size_t k = 0; k < t.rows.size(); ++k) {
      out << (k ? ",\n " : "") << "{";
      for (std::size_t i = 0; i < t.columns.size(); ++i) {
        out << (i ? ", " : "") << JsonString(t.columns[i]) << ": ";
        const auto& c = t.rows[k][i];
        const data::CellKind kind = t.kinds[k][i];
        if (!c)
          out << "null";
        else
          out << (kind == data::CellKind::kInteger || kind == data::CellKind::kReal ? *c : JsonString(*c));
      }
      out << "}";
    }
    out << "]\n";
  } else {
    std::vector<std::size_t> w(t.columns.size());
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = t.columns[i].size();
    for (const auto& r : t.rows)
      for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::max(w[i], r[i] ? r[i]->size() : 4);
    auto line = [&](const std::vector<std::string>& cells) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        out << (i ? "  " : "") << cells[i];
        if (i + 1 < cells.size()) out << std::string(w[i] - cells[i].size(), ' ');
      }
      out << "\n";
    };
    line(t.columns);
    for (const auto& r : t.rows) {
      std::vector<std::string> cells;
      for (const auto& c : r) cells.push_back(c ? *c : "NULL");
      line(cells);
    }
  }
}

}  // namespace homeo::engine
