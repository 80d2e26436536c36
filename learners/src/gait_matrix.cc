#include "homeo/learners/gait_matrix.h"

#include "homeo/learners/model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace homeo::learners {

CorrelationEstimator::CorrelationEstimator(int sensors, int motors, double tau_w) : tau_w_(tau_w), alpha_(0) {
  if (sensors < 1 || motors < 1) throw std::invalid_argument("CorrelationEstimator: sensors and motors must be >= 1");
  if (!(tau_w >= 1.0) || !std::isfinite(tau_w))
    throw std::invalid_argument("CorrelationEstimator: tau_w must be finite and >= 1 (steps)");
  alpha_ = 1.0 / tau_w;
  mean_x_.resize(sensors);
  var_x_.resize(sensors);
  xt_.resize(sensors);
  mean_y_.resize(motors);
  var_y_.resize(motors);
  yt_.resize(motors);
  cov_.resize(motors, sensors);
  rcov_.resize(motors, sensors);
  Reset();
}

void CorrelationEstimator::Reset() {
  steps_ = 0;
  mean_x_.setZero();
  var_x_.setZero();
  xt_.setZero();
  mean_y_.setZero();
  var_y_.setZero();
  yt_.setZero();
  mean_r_ = var_r_ = 0;
  cov_.setZero();
  rcov_.setZero();
}

void CorrelationEstimator::Update(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double r) {
  if (x.size() != Sensors() || y.size() != Motors())
    throw std::invalid_argument("CorrelationEstimator::Update: x must have n, y m elements");
  const double a = alpha_, keep = 1.0 - alpha_;
  const double rp = std::max(r, 0.0);
  // Inner means first (causal: they include this step), then the centred values.
  mean_x_ = keep * mean_x_ + a * x;
  mean_y_ = keep * mean_y_ + a * y;
  mean_r_ = keep * mean_r_ + a * rp;
  xt_ = x - mean_x_;
  yt_ = y - mean_y_;
  const double rt = rp - mean_r_;
  var_x_ = keep * var_x_ + a * xt_.cwiseAbs2();
  var_y_ = keep * var_y_ + a * yt_.cwiseAbs2();
  var_r_ = keep * var_r_ + a * rt * rt;
  const Eigen::Index m = cov_.rows(), n = cov_.cols();
  for (Eigen::Index j = 0; j < n; ++j) {
    const double xj = xt_[j];
    for (Eigen::Index i = 0; i < m; ++i) {
      const double p = yt_[i] * xj;
      cov_(i, j) = keep * cov_(i, j) + a * p;
      rcov_(i, j) = keep * rcov_(i, j) + a * rp * p;
    }
  }
  ++steps_;
}

void CorrelationEstimator::VisitState(StateArchive& a) {
  // Not visited: tau_w_ and alpha_ (configuration).
  a.Tag("correlation_estimator");
  a(steps_);
  a(mean_x_);
  a(mean_y_);
  a(var_x_);
  a(var_y_);
  a(xt_);
  a(yt_);
  a(mean_r_);
  a(var_r_);
  a(cov_);
  a(rcov_);
}

Eigen::MatrixXd CorrelationEstimator::Correlation() const {
  Eigen::MatrixXd w(Motors(), Sensors());
  Correlation(w);
  return w;
}

void CorrelationEstimator::Correlation(Eigen::MatrixXd& w) const {
  const Eigen::Index m = cov_.rows(), n = cov_.cols();
  if (w.rows() != m || w.cols() != n) w.resize(m, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      const double den = std::sqrt(var_y_[i] * var_x_[j]);
      w(i, j) = den < kEpsilon ? 0.0 : cov_(i, j) / den;
    }
}

Eigen::MatrixXd CorrelationEstimator::RewardWeighted(RewardWeighting mode) const {
  Eigen::MatrixXd w(Motors(), Sensors());
  RewardWeighted(mode, w);
  return w;
}

void CorrelationEstimator::RewardWeighted(RewardWeighting mode, Eigen::MatrixXd& w) const {
  const Eigen::Index m = rcov_.rows(), n = rcov_.cols();
  if (w.rows() != m || w.cols() != n) w.resize(m, n);
  switch (mode) {
    case RewardWeighting::kAsPrinted:
      if (var_r_ < kEpsilon) {
        w.setZero();
        return;
      }
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < m; ++i)
          w(i, j) = rcov_(i, j) / (std::sqrt(var_r_ * var_y_[i] * var_x_[j]) + kEpsilon);
      return;
    case RewardWeighting::kRewardWeightedCorr:
      if (mean_r_ < kEpsilon) {
        w.setZero();
        return;
      }
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < m; ++i) {
          const double den = std::sqrt(var_y_[i] * var_x_[j]);
          w(i, j) = den < kEpsilon ? 0.0 : rcov_(i, j) / (mean_r_ * den);
        }
      return;
  }
  throw std::invalid_argument("CorrelationEstimator::RewardWeighted: unknown mode");
}

MatrixAverage::MatrixAverage(int rows, int cols, double eps_w)
    : MatrixAverage(Eigen::MatrixXd::Zero(std::max(rows, 0), std::max(cols, 0)), eps_w) {}

MatrixAverage::MatrixAverage(Eigen::MatrixXd initial, double eps_w) : eps_w_(eps_w), w_(std::move(initial)) {
  if (!(eps_w > 0.0 && eps_w <= 1.0)) throw std::invalid_argument("MatrixAverage: eps_w must be in (0, 1]");
  if (w_.rows() < 1 || w_.cols() < 1) throw std::invalid_argument("MatrixAverage: the matrix must be at least 1 x 1");
  if (!w_.allFinite()) throw std::invalid_argument("MatrixAverage: the initial matrix must be finite");
}

void MatrixAverage::Update(const Eigen::MatrixXd& w_reward) {
  if (w_reward.rows() != w_.rows() || w_reward.cols() != w_.cols())
    throw std::invalid_argument("MatrixAverage::Update: the matrix must have the average's shape");
  w_ = eps_w_ * w_reward + (1.0 - eps_w_) * w_;
}

void MatrixAverage::VisitState(StateArchive& a) {
  a.Tag("matrix_average");
  a(w_);  // in place: Value() may be pointed to
}

double ClosedLoopGain(const Eigen::MatrixXd& w, double rho_target) {
  if (!(rho_target > 0.0) || !std::isfinite(rho_target))
    throw std::invalid_argument("ClosedLoopGain: rho_target must be finite and > 0");
  if (w.rows() < 1 || w.rows() != w.cols()) throw std::invalid_argument("ClosedLoopGain: W must be square, >= 1 x 1");
  if (!w.allFinite()) throw std::invalid_argument("ClosedLoopGain: W must be finite");
  const double rho = SpectralRadius(w);
  if (!(rho > 1e-12 * w.norm())) return 0.0;
  return rho_target / rho;
}

void ClosedLoop(const Eigen::MatrixXd& w, double g, const Eigen::VectorXd& x, Eigen::VectorXd& y) {
  if (x.size() != w.cols()) throw std::invalid_argument("ClosedLoop: x must have as many elements as W has columns");
  if (y.size() != w.rows()) y.resize(w.rows());
  y.noalias() = w * x;
  for (Eigen::Index i = 0; i < y.size(); ++i) y[i] = std::clamp(g * y[i], -1.0, 1.0);
}

Eigen::MatrixXd DesignedTripodMatrix(double rho, double phi) {
  if (!(rho > 0.0) || !std::isfinite(rho) || !std::isfinite(phi))
    throw std::invalid_argument("DesignedTripodMatrix: rho must be finite and > 0, phi finite");
  const double a = rho * std::cos(phi), b = rho * std::sin(phi);
  Eigen::MatrixXd w(2 * kHexapodLegs, 2 * kHexapodLegs);
  for (int l = 0; l < kHexapodLegs; ++l)      // motor leg (rows)
    for (int k = 0; k < kHexapodLegs; ++k) {  // sensor leg (columns)
      const double c = kTripodSigns[l] * kTripodSigns[k] / kHexapodLegs;
      // Q on (up/down, front/back): up/down' = a·up/down − b·front/back, front/back' = b·up/down + a·front/back.
      w(UpDownIndex(l), UpDownIndex(k)) = c * a;
      w(UpDownIndex(l), FrontBackIndex(k)) = -c * b;
      w(FrontBackIndex(l), UpDownIndex(k)) = c * b;
      w(FrontBackIndex(l), FrontBackIndex(k)) = c * a;
    }
  return w;
}

}  // namespace homeo::learners
