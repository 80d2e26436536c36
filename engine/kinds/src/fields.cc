#include "homeo/kinds/fields.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace homeo::engine {

std::string ValueText(const Value& v) {
  if (auto b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (auto i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (auto d = std::get_if<double>(&v)) {
    char buf[40];
    // Shortest text that reads back to the same double.
    // Plain notation for magnitudes in [1e-4, 1e15), exponent notation outside.
    const double a = std::abs(*d);
    const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15);
    for (int prec = 1; prec <= 17; ++prec) {
      std::snprintf(buf, sizeof buf, "%.*g", prec, *d);
      if (std::strtod(buf, nullptr) == *d && (!plain || !std::strchr(buf, 'e'))) break;
    }
    std::string s = buf;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  }
  const std::string& s = std::get<std::string>(v);
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += static_cast<char>(c);
    else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else out += static_cast<char>(c);
  }
  return out + "\"";
}

}  // namespace homeo::engine
