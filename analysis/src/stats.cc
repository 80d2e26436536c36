#include "homeo/analysis/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace homeo::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// ln Γ(a) − ln Γ(a + b) for a >= 10 by Stirling's series, written so that nothing cancels:
/// the plain difference of two log-gammas of size a·ln a loses digits for large a (large df).
double LogGammaRatio(double a, double b) {
  auto series = [](double x) {
    const double x2 = x * x;
    return (1.0 / 12 - (1.0 / 360 - (1.0 / 1260 - 1.0 / (1680 * x2)) / x2) / x2) / x;
  };
  return -(a - 0.5) * std::log1p(b / a) - b * std::log(a + b) + b + series(a) - series(a + b);
}

/// ln B(a, b), accurate when one of a, b is large (a Student t with many degrees of freedom).
double LogBeta(double a, double b) {
  const double big = std::max(a, b), small = std::min(a, b);
  if (big >= 10) return std::lgamma(small) + LogGammaRatio(big, small);
  return std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b);
}

/// The continued fraction of I_x(a, b) (modified Lentz), valid for x < (a + 1) / (a + b + 2);
/// y = 1 − x is passed in so that it keeps its digits when x is near 1:
/// I_x(a, b) = x^a y^b / (a B(a, b)) / (1 + d_1 / (1 + d_2 / (1 + ...))) with
/// d_{2m+1} = −(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)) and d_{2m} = m (b − m) x / ((a + 2m − 1)(a + 2m)).
double BetaFraction(double a, double b, double x, double y) {
  constexpr double kTiny = 1e-300, kEps = 1e-16;
  double f = 1, c = 1, d = 0;
  for (int j = 1; j <= 5000; ++j) {
    const int m = j / 2;
    const double dj = (j % 2 == 1) ? -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
                                   : m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m));
    d = 1 + dj * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1 + dj / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double delta = c * d;
    f *= delta;
    if (std::fabs(delta - 1) < kEps) break;
  }
  // ln x from y when x is near 1 (and the other way round): a·ln x must keep its digits for large a.
  const double ln_x = x < 0.5 ? std::log(x) : std::log1p(-y), ln_y = y < 0.5 ? std::log(y) : std::log1p(-x);
  return std::exp(a * ln_x + b * ln_y - LogBeta(a, b)) / (a * f);
}

/// I_x(a, b) given x and y = 1 − x, choosing the side on which the fraction converges fast
/// (I_x(a, b) = 1 − I_y(b, a)).
double IncompleteBeta(double a, double b, double x, double y) {
  if (x <= 0) return 0;
  if (y <= 0) return 1;
  if (x < (a + 1) / (a + b + 2)) return BetaFraction(a, b, x, y);
  return 1 - BetaFraction(b, a, y, x);
}

/// P(T > t) for t >= 0: half of I_{df/(df+t²)}(df/2, 1/2); the normal tail beyond df = 1e15.
double UpperTail(double t, double df) {
  if (df > 1e15) return 0.5 * std::erfc(t / std::sqrt(2.0));
  const double t2 = t * t;
  return 0.5 * IncompleteBeta(df / 2, 0.5, df / (df + t2), t2 / (df + t2));
}

void CheckLevel(double level) {
  if (!(level > 0 && level < 1)) throw std::invalid_argument("confidence level must be in (0, 1)");
}

double SampleVariance(const std::vector<double>& v, double mean) {
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return ss / static_cast<double>(v.size() - 1);
}

double MeanOf(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

}  // namespace

double RegularisedIncompleteBeta(double a, double b, double x) {
  if (!(a > 0 && b > 0) || !(x >= 0 && x <= 1)) throw std::invalid_argument("incomplete beta: a, b > 0, x in [0, 1]");
  return IncompleteBeta(a, b, x, 1 - x);
}

double StudentTCdf(double t, double df) {
  if (!(df > 0)) throw std::invalid_argument("Student t: degrees of freedom must be > 0");
  if (std::isnan(t)) return t;
  if (t == 0) return 0.5;
  const double tail = UpperTail(std::fabs(t), df);
  return t > 0 ? 1 - tail : tail;
}

double StudentTQuantile(double p, double df) {
  if (!(df > 0)) throw std::invalid_argument("Student t: degrees of freedom must be > 0");
  if (!(p > 0 && p < 1)) throw std::invalid_argument("Student t quantile: p must be in (0, 1)");
  if (p == 0.5) return 0;
  if (p < 0.5) return -StudentTQuantile(1 - p, df);
  // Solve P(T > t) = 1 − p on the tail (no cancellation near p = 1), bracketing then bisecting
  // to the last bit: the tail falls monotonically in t.
  const double q = 1 - p;
  double lo = 0, hi = 1;
  while (UpperTail(hi, df) > q) {
    lo = hi;
    hi *= 2;
    if (hi > 1e300) return kInf;
  }
  for (int i = 0; i < 2000 && hi - lo > 4e-16 * hi; ++i) {
    const double mid = lo + (hi - lo) / 2;
    if (mid <= lo || mid >= hi) break;
    (UpperTail(mid, df) > q ? lo : hi) = mid;
  }
  return lo + (hi - lo) / 2;
}

Interval MeanInterval(const std::vector<double>& values, double level) {
  CheckLevel(level);
  const std::size_t n = values.size();
  if (n < 2) throw std::invalid_argument("a confidence interval of a mean needs at least 2 values");
  const double mean = MeanOf(values);
  const double half = StudentTQuantile((1 + level) / 2, static_cast<double>(n - 1)) *
                      std::sqrt(SampleVariance(values, mean) / static_cast<double>(n));
  return {mean, mean - half, mean + half};
}

std::vector<double> AverageRanks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> ranks(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i + 1;
    while (j < order.size() && values[order[j]] == values[order[i]]) ++j;
    const double average = static_cast<double>(i + 1 + j) / 2;  // ranks i+1 .. j share their mean
    for (std::size_t k = i; k < j; ++k) ranks[order[k]] = average;
    i = j;
  }
  return ranks;
}

double Spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("Spearman: x and y must have the same length");
  if (x.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> rx = AverageRanks(x), ry = AverageRanks(y);
  const double mx = MeanOf(rx), my = MeanOf(ry);
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < rx.size(); ++i) {
    sxy += (rx[i] - mx) * (ry[i] - my);
    sxx += (rx[i] - mx) * (rx[i] - mx);
    syy += (ry[i] - my) * (ry[i] - my);
  }
  if (sxx == 0 || syy == 0) return std::numeric_limits<double>::quiet_NaN();
  return std::clamp(sxy / std::sqrt(sxx * syy), -1.0, 1.0);
}

Interval FisherInterval(double rho, std::size_t n, double level) {
  CheckLevel(level);
  if (n < 4) throw std::invalid_argument("a Fisher interval needs at least 4 pairs");
  if (!(rho >= -1 && rho <= 1)) throw std::invalid_argument("a correlation must be in [-1, 1]");
  const double z = std::atanh(rho);  // ±infinity at ρ = ±1: the interval collapses onto ρ
  const double se = 1.06 / std::sqrt(static_cast<double>(n - 3));
  const double zq = StudentTQuantile((1 + level) / 2, kInf);
  return {rho, std::tanh(z - zq * se), std::tanh(z + zq * se)};
}

WelchResult WelchInterval(const std::vector<double>& a, const std::vector<double>& b, double level) {
  CheckLevel(level);
  if (a.size() < 2 || b.size() < 2) throw std::invalid_argument("Welch's interval needs at least 2 values per side");
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double ma = MeanOf(a), mb = MeanOf(b);
  const double va = SampleVariance(a, ma) / na, vb = SampleVariance(b, mb) / nb;
  WelchResult r;
  r.se = std::sqrt(va + vb);
  r.df = r.se == 0 ? kInf : (va + vb) * (va + vb) / (va * va / (na - 1) + vb * vb / (nb - 1));
  const double half = r.se == 0 ? 0 : StudentTQuantile((1 + level) / 2, r.df) * r.se;
  r.difference = {ma - mb, ma - mb - half, ma - mb + half};
  return r;
}

}  // namespace homeo::analysis
