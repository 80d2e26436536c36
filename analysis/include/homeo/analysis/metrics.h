#pragma once
// Streaming metric accumulators: fed once per control step after warm-up, no allocation per
// sample. Each returns its summary value when the trial ends.

#include <cstdint>
#include <vector>

namespace homeo::analysis {

/// Mean of the finite samples; NaN when no finite sample was added (e.g. no model).
class Mean {
 public:
  void Add(double v);
  double Value() const;
  std::int64_t Count() const { return n_; }

 private:
  double sum_ = 0.0;
  std::int64_t n_ = 0;
};

/// Fraction in [0, 1] of the cells of an nx × ny grid over [x0, x1] × [y0, y1] visited at least
/// once. Samples outside the box count in the nearest edge cell.
class GridCoverage {
 public:
  GridCoverage(double x0, double x1, int nx, double y0, double y1, int ny);
  void Add(double x, double y);
  double Fraction() const;
  int VisitedCells() const { return visited_count_; }
  int CellCount() const { return nx_ * ny_; }
  /// Visit counts, row-major [ix * ny + iy].
  const std::vector<std::int64_t>& Counts() const { return counts_; }

 private:
  double x0_, x1_, y0_, y1_;
  int nx_, ny_;
  std::vector<std::int64_t> counts_;
  int visited_count_ = 0;
};

/// Counts full turns of an angle: complete 2π rotations in one direction without reversing.
/// Fed the wrapped angle θ ∈ (−π, π] each step (steps must move less than π); a reversal of the
/// direction of rotation restarts the count of the current turn.
class FullTurns {
 public:
  void Add(double theta);
  std::int64_t Value() const { return turns_; }
  std::int64_t Positive() const { return positive_; }  ///< turns with the angle increasing
  std::int64_t Negative() const { return turns_ - positive_; }

 private:
  std::int64_t positive_ = 0;
  bool started_ = false;
  double last_ = 0.0;     // last wrapped angle
  double unwrapped_ = 0;  // accumulated angle
  double ref_ = 0.0;      // unwrapped angle where the current turn started
  int dir_ = 0;           // +1 / −1 current direction, 0 unknown
  std::int64_t turns_ = 0;
};

/// Distance travelled in the plane (m): the sum of the planar steps between successive samples.
class PathLength {
 public:
  void Add(double x, double y);
  double Value() const { return length_; }
  std::int64_t Samples() const { return n_; }

 private:
  double x_ = 0, y_ = 0, length_ = 0;
  std::int64_t n_ = 0;
};

/// Share in [0, 1] of the steps between consecutive planar positions in which the point moved less
/// than `min_step` (a body that "did not move"); NaN before the second sample.
class StillShare {
 public:
  explicit StillShare(double min_step) : min_step_(min_step) {}
  void Add(double x, double y);
  double Value() const;

 private:
  double min_step_;
  double x_ = 0, y_ = 0;
  std::int64_t n_ = 0, still_ = 0;
};

/// Number of sign changes of a signal (zeros keep the previous sign).
class SignChanges {
 public:
  void Add(double v);
  std::int64_t Value() const { return changes_; }

 private:
  int sign_ = 0;
  std::int64_t changes_ = 0;
};

}  // namespace homeo::analysis
