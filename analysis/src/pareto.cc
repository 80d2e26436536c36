#include "homeo/analysis/pareto.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "homeo/analysis/stats.h"

namespace homeo::analysis {
namespace {

using Point = std::vector<double>;

// Points turned into "minimise everything" form.
std::vector<Point> Minimised(const std::vector<Point>& points, const Senses& senses) {
  std::vector<Point> out = points;
  for (auto& p : out) {
    if (p.size() != senses.size()) throw std::invalid_argument("pareto: a point has the wrong number of objectives");
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (senses[k] != 1 && senses[k] != -1) throw std::invalid_argument("pareto: senses must be +1 or -1");
      if (!std::isfinite(p[k])) throw std::invalid_argument("pareto: objective values must be finite");
      if (senses[k] == 1) p[k] = -p[k];
    }
  }
  return out;
}

bool Dominates(const Point& a, const Point& b) {  // minimisation
  bool better = false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k] > b[k]) return false;
    if (a[k] < b[k]) better = true;
  }
  return better;
}

// Indices of the non-dominated points among `idx` (minimisation).
std::vector<std::size_t> Front(const std::vector<Point>& p, const std::vector<std::size_t>& idx) {
  std::vector<std::size_t> front;
  if (!idx.empty() && p[idx[0]].size() == 2) {
    // Sort by (f0, f1); a point is non-dominated iff its f1 is below every f1 seen before with a
    // smaller f0, or equal to the previous point (ties share a rank).
    std::vector<std::size_t> s = idx;
    std::sort(s.begin(), s.end(), [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
    double best = std::numeric_limits<double>::infinity();
    const Point* last = nullptr;
    for (std::size_t i : s) {
      if (last && p[i] == *last) {
        front.push_back(i);  // a duplicate of a front point
        continue;
      }
      if (p[i][1] < best) {
        front.push_back(i);
        best = p[i][1];
        last = &p[i];
      } else {
        last = nullptr;
      }
    }
    return front;
  }
  for (std::size_t i : idx) {
    bool dominated = false;
    for (std::size_t j : idx)
      if (j != i && Dominates(p[j], p[i])) {
        dominated = true;
        break;
      }
    if (!dominated) front.push_back(i);
  }
  return front;
}

// Hypervolume of minimisation points all strictly below ref, by slicing along the last axis.
double Volume(std::vector<Point> pts, const Point& ref) {
  if (pts.empty()) return 0.0;
  const std::size_t k = ref.size();
  if (k == 1) {
    double best = ref[0];
    for (const auto& q : pts) best = std::min(best, q[0]);
    return ref[0] - best;
  }
  if (k == 2) {
    std::sort(pts.begin(), pts.end());
    double v = 0, prev = ref[1];
    for (const auto& q : pts)
      if (q[1] < prev) {
        v += (ref[0] - q[0]) * (prev - q[1]);
        prev = q[1];
      }
    return v;
  }
  // Slice along the last objective: between consecutive values, the (k−1)-volume of the points
  // at or below the slice.
  std::sort(pts.begin(), pts.end(), [&](const Point& a, const Point& b) { return a[k - 1] < b[k - 1]; });
  double v = 0;
  std::vector<Point> active;
  const Point sub(ref.begin(), ref.end() - 1);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    active.emplace_back(pts[i].begin(), pts[i].end() - 1);
    const double top = i + 1 < pts.size() ? pts[i + 1][k - 1] : ref[k - 1];
    const double h = top - pts[i][k - 1];
    if (h > 0) v += h * Volume(active, sub);
  }
  return v;
}

}  // namespace

Summary Summarise(const std::vector<double>& values) {
  Summary s;
  s.n = values.size();
  if (s.n == 0) return s;
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(s.n);
  if (s.n < 2) return s;
  double ss = 0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(s.n - 1));
  s.ci95 = StudentTQuantile(0.975, static_cast<double>(s.n - 1)) * s.sd / std::sqrt(static_cast<double>(s.n));
  return s;
}

std::vector<int> ParetoRanks(const std::vector<Point>& points, const Senses& senses) {
  const std::vector<Point> p = Minimised(points, senses);
  std::vector<int> rank(p.size(), 0);
  std::vector<std::size_t> left(p.size());
  std::iota(left.begin(), left.end(), 0);
  for (int r = 1; !left.empty(); ++r) {
    const auto front = Front(p, left);
    for (std::size_t i : front) rank[i] = r;
    std::vector<std::size_t> rest;
    for (std::size_t i : left)
      if (rank[i] == 0) rest.push_back(i);
    left.swap(rest);
  }
  return rank;
}

double Hypervolume(const std::vector<Point>& points, const Senses& senses, const std::vector<double>& ref) {
  if (ref.size() != senses.size()) throw std::invalid_argument("hypervolume: the reference point has the wrong size");
  const std::vector<Point> p = Minimised(points, senses);
  Point r = ref;
  for (std::size_t k = 0; k < r.size(); ++k)
    if (senses[k] == 1) r[k] = -r[k];
  std::vector<Point> inside;
  for (const auto& q : p) {
    bool ok = true;
    for (std::size_t k = 0; k < q.size(); ++k) ok = ok && q[k] < r[k];
    if (ok) inside.push_back(q);
  }
  return Volume(inside, r);
}

std::vector<double> DerivedReference(const std::vector<Point>& points, const Senses& senses) {
  std::vector<double> ref(senses.size());
  for (std::size_t k = 0; k < senses.size(); ++k) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& q : points) {
      lo = std::min(lo, q.at(k));
      hi = std::max(hi, q.at(k));
    }
    const double margin = hi > lo ? 0.1 * (hi - lo) : 1.0;
    ref[k] = senses[k] == 1 ? lo - margin : hi + margin;
  }
  return ref;
}

}  // namespace homeo::analysis
