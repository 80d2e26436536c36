#include "homeo/analysis/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace homeo::analysis {

void Mean::Add(double v) {
  if (!std::isfinite(v)) return;
  sum_ += v;
  ++n_;
}

double Mean::Value() const {
  return n_ > 0 ? sum_ / static_cast<double>(n_) : std::numeric_limits<double>::quiet_NaN();
}

GridCoverage::GridCoverage(double x0, double x1, int nx, double y0, double y1, int ny)
    : x0_(x0),
      x1_(x1),
      y0_(y0),
      y1_(y1),
      nx_(nx),
      ny_(ny),
      counts_(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0) {}

static int Cell(double v, double lo, double hi, int n) {
  if (!(v > lo)) return 0;  // also NaN
  const int i = static_cast<int>((v - lo) / (hi - lo) * n);
  return std::clamp(i, 0, n - 1);
}

void GridCoverage::Add(double x, double y) {
  const int ix = Cell(x, x0_, x1_, nx_), iy = Cell(y, y0_, y1_, ny_);
  auto& c = counts_[static_cast<std::size_t>(ix) * ny_ + iy];
  if (c++ == 0) ++visited_count_;
}

double GridCoverage::Fraction() const { return static_cast<double>(visited_count_) / static_cast<double>(CellCount()); }

void FullTurns::Add(double theta) {
  if (!std::isfinite(theta)) return;
  if (!started_) {
    started_ = true;
    last_ = theta;
    ref_ = unwrapped_ = 0.0;
    return;
  }
  double d = theta - last_;
  // Shortest angular difference (the step moved less than π).
  if (d > std::numbers::pi) d -= 2 * std::numbers::pi;
  if (d < -std::numbers::pi) d += 2 * std::numbers::pi;
  last_ = theta;
  if (d == 0.0) return;
  const int dir = d > 0 ? 1 : -1;
  if (dir != dir_) {  // reversal: a new turn starts here
    dir_ = dir;
    ref_ = unwrapped_;
  }
  unwrapped_ += d;
  if (std::abs(unwrapped_ - ref_) >= 2 * std::numbers::pi) {
    ++turns_;
    if (dir > 0) ++positive_;
    ref_ += dir * 2 * std::numbers::pi;
  }
}

void PathLength::Add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  if (n_ > 0) length_ += std::hypot(x - x_, y - y_);
  x_ = x;
  y_ = y;
  ++n_;
}

void StillShare::Add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  if (n_ > 0 && std::hypot(x - x_, y - y_) < min_step_) ++still_;
  x_ = x;
  y_ = y;
  ++n_;
}

double StillShare::Value() const {
  return n_ > 1 ? static_cast<double>(still_) / static_cast<double>(n_ - 1) : std::numeric_limits<double>::quiet_NaN();
}

void SignChanges::Add(double v) {
  if (!(v > 0.0) && !(v < 0.0)) return;
  const int s = v > 0.0 ? 1 : -1;
  if (sign_ != 0 && s != sign_) ++changes_;
  sign_ = s;
}

}  // namespace homeo::analysis
