#pragma once
// Printing query results: aligned text table, CSV (RFC 4180 quoting) or JSON (typed by cell).

#include <ostream>
#include <string>
#include <vector>

#include "homeo/data/results_db.h"

namespace homeo::engine {

/// True for "table", "csv" and "json".
bool IsOutputFormat(const std::string& format);

/// Prints `t` in `format`; NULL is "NULL" in a table, empty in CSV, null in JSON.
void PrintTable(const data::ResultsDb::Table& t, const std::string& format, std::ostream& out);

/// The items joined by `sep`.
std::string Join(const std::vector<std::string>& items, const std::string& sep = ", ");

/// An SQL identifier in double quotes ("robot.kind"), inner quotes doubled.
std::string QuoteIdent(const std::string& name);

/// A number in at most `digits` significant digits, for tables people read.
std::string ShortNumber(double v, int digits);

/// A JSON string literal (quotes, backslashes and control characters escaped).
std::string JsonString(const std::string& s);

/// The shortest decimal text that reads back to `v` ("null" when not finite).
std::string JsonNumber(double v);

}  // namespace homeo::engine
