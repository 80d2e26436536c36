#pragma once
// The one formatter of doubles for text that is read back (trial keys, JSON, query results):
// the fewest significant digits that read back to the same double, printed as printf's %g
// prints them, in plain notation for magnitudes in [1e-4, 1e15) and exponent notation
// ("1e-06", "2.5e+20") outside; non-finite values as "inf", "-inf", "nan".
//
// Trial keys hash this text, so its output must never change: it keeps the precision loop the
// keys were made with. std::to_chars's shortest form differs on exact decimal ties (2^-24 is
// 5.9604644775390625e-08 here, 5.960464477539063e-08 there) and would change those keys.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace homeo {

inline std::string ShortestText(double v) {
  char buf[40];
  const double a = std::abs(v);
  const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15);
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if ((std::strtod(buf, nullptr) == v || !std::isfinite(v)) && (!plain || !std::strchr(buf, 'e'))) break;
  }
  return buf;
}

}  // namespace homeo
