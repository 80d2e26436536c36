#pragma once
// The one formatter of doubles for text that is read back (trial keys, JSON, query results):
// the shortest digits that read back to the same double (std::to_chars), in plain notation
// for magnitudes in [1e-4, 1e15) and exponent notation ("1e-06", "2.5e+20") outside, as
// printf's %g would print those digits. Non-finite values as "inf", "-inf", "nan".

#include <charconv>
#include <cmath>
#include <string>

namespace homeo {

inline std::string ShortestText(double v) {
  char buf[64];
  const double a = std::abs(v);
  const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15) || !std::isfinite(v);
  const auto r =
      std::to_chars(buf, buf + sizeof buf, v, plain ? std::chars_format::fixed : std::chars_format::scientific);
  return std::string(buf, r.ptr);
}

}  // namespace homeo
