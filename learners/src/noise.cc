#include "homeo/learners/noise.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace homeo::learners {

ColouredNoiseController::ColouredNoiseController(const ColouredNoiseParams& p, Rng& rng) : p_(p), rng_(rng) {
  if (p_.n < 1 || p_.m < 1) throw std::invalid_argument("ColouredNoiseController: n and m must be >= 1");
  if (!(p_.tau >= 1.0)) throw std::invalid_argument("ColouredNoiseController: tau must be >= 1");
  C_ = Eigen::MatrixXd::Zero(p_.m, p_.n);
  h_ = Eigen::MatrixXd::Zero(p_.m, 1);
  nan_ = Eigen::VectorXd::Constant(p_.n, std::numeric_limits<double>::quiet_NaN());
  rho_ = 1.0 - 1.0 / p_.tau;
  gain_ = 1.0 / std::sqrt(p_.tau);
}

void ColouredNoiseController::Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) {
  // c ← (1 − 1/τ) c + n/√τ for every element of C, then of h (docs/equations.md, eq 4.20)
  for (Eigen::Index j = 0; j < C_.cols(); ++j)
    for (Eigen::Index i = 0; i < C_.rows(); ++i)
      C_(i, j) = rho_ * C_(i, j) + gain_ * rng_.Uniform(-p_.amplitude, p_.amplitude);
  for (Eigen::Index i = 0; i < h_.rows(); ++i)
    h_(i, 0) = rho_ * h_(i, 0) + gain_ * rng_.Uniform(-p_.amplitude, p_.amplitude);
  if (y.size() != p_.m) y.resize(p_.m);
  y.noalias() = C_ * x;
  y += h_.col(0);
  y.array() = y.array().tanh();
}

std::vector<NamedMatrix> ColouredNoiseController::Parameters() const {
  return {{"controller/C", &C_}, {"controller/h", &h_}};
}

}  // namespace homeo::learners
