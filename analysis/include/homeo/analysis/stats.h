#pragma once
// Inference for the claims of a study (`homeo check`, docs/claims.md): the Student t quantile,
// confidence intervals of a mean, Spearman's rank correlation with a Fisher-z interval, and
// Welch's interval for a difference of means. Pure functions, no dependencies.

#include <cstddef>
#include <vector>

namespace homeo::analysis {

/// The regularised incomplete beta function I_x(a, b) for a, b > 0 and x in [0, 1], by its
/// continued fraction (relative accuracy about 1e-14).
double RegularisedIncompleteBeta(double a, double b, double x);

/// P(T <= t) for Student's t with `df` > 0 degrees of freedom; df = +infinity is the standard
/// normal distribution.
double StudentTCdf(double t, double df);

/// The t with P(T <= t) = p (0 < p < 1), found by bisection of StudentTCdf to full double
/// precision; df = +infinity gives the standard normal quantile.
double StudentTQuantile(double p, double df);

/// An estimate with the bounds of its confidence interval.
struct Interval {
  double estimate = 0, low = 0, high = 0;
};

/// The mean of `values` with its two-sided `level` confidence interval, mean ± t_{(1+level)/2, n−1}
/// · sd / √n. Needs n >= 2 (std::invalid_argument otherwise).
Interval MeanInterval(const std::vector<double>& values, double level = 0.95);

/// The ranks 1..n of `values`, tied values sharing the average of their ranks.
std::vector<double> AverageRanks(const std::vector<double>& values);

/// Spearman's rank correlation: the Pearson correlation of the average ranks (so ties are handled
/// exactly). NaN when either variable is constant. Needs x.size() == y.size().
double Spearman(const std::vector<double>& x, const std::vector<double>& y);

/// A `level` confidence interval of a rank correlation `rho` of `n` >= 4 pairs by Fisher's z
/// transform with the standard error 1.06 / √(n − 3) of Fieller, Hartley and Pearson (1957) for
/// Spearman's ρ (Pearson's r would use 1 / √(n − 3)): tanh(atanh ρ ± z_{(1+level)/2} · se).
/// ρ = ±1 gives the degenerate interval [±1, ±1].
Interval FisherInterval(double rho, std::size_t n, double level = 0.95);

/// Welch's interval of the difference of means mean(a) − mean(b): the standard error
/// √(s_a²/n_a + s_b²/n_b) and the Welch–Satterthwaite degrees of freedom (+infinity when both
/// samples are constant, then the interval is the difference itself). Needs n_a, n_b >= 2.
struct WelchResult {
  Interval difference;
  double se = 0, df = 0;
};
WelchResult WelchInterval(const std::vector<double>& a, const std::vector<double>& b, double level = 0.95);

}  // namespace homeo::analysis
