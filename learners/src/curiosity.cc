#include "homeo/learners/curiosity.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace homeo::learners {
namespace {
double Clip(double v, double limit) { return limit > 0.0 ? std::clamp(v, -limit, limit) : v; }
}  // namespace

CuriosityController::CuriosityController(const CuriosityParams& p, std::unique_ptr<ForwardModel> model)
    : p_(p), model_(std::move(model)), pred_error_(std::numeric_limits<double>::quiet_NaN()) {
  if (p_.n < 1 || p_.m < 1) throw std::invalid_argument("CuriosityController: n and m must be >= 1");
  if (p_.theta < 1) throw std::invalid_argument("CuriosityController: theta must be >= 1");
  if (!(p_.tau >= 1.0)) throw std::invalid_argument("CuriosityController: tau must be >= 1");
  if (!(p_.delta > 0.0)) throw std::invalid_argument("CuriosityController: delta must be > 0");
  if (!model_ || model_->n() != p_.n || model_->m() != p_.m)
    throw std::invalid_argument("CuriosityController: the model's n and m must match the controller's");
  C_ = p_.c_init * Eigen::MatrixXd::Identity(p_.m, p_.n);
  h_ = Eigen::MatrixXd::Constant(p_.m, 1, p_.h_init);
  x_prev_ = Eigen::VectorXd::Zero(p_.n);
  y_prev_ = Eigen::VectorXd::Zero(p_.m);
  xhat_next_ = Eigen::VectorXd::Zero(p_.n);
  xi_ = Eigen::VectorXd::Zero(p_.n);
  gp_ = Eigen::VectorXd::Zero(p_.m);
  model_->Map(x_prev_, y_prev_, xhat_next_);
  const std::size_t slots = static_cast<std::size_t>(p_.theta) + 1;
  mu_hist_.assign(slots, Eigen::VectorXd::Zero(p_.m));
  x_hist_.assign(slots, Eigen::VectorXd::Zero(p_.n));
  e_hist_.assign(slots, 0.0);
}

void CuriosityController::Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) {
  if (x.size() != p_.n) throw std::invalid_argument("CuriosityController::Step: wrong sensor vector size");
  if (have_prev_) {
    xi_ = x - xhat_next_;
    pred_error_ = xi_.squaredNorm();
    // ⟨E_t⟩: exponential average with time constant τ (thesis eq 3.45)
    mean_error_ = updates_ == 0 ? pred_error_ : mean_error_ + (pred_error_ - mean_error_) / p_.tau;
    const std::size_t slots = mu_hist_.size();
    const std::size_t now = static_cast<std::size_t>(updates_) % slots;
    const std::size_t then = static_cast<std::size_t>(updates_ + 1) % slots;  // t − θ
    // μ_t = G'_{t−1} M_yᵀ ξ_t, M_y at the last prediction point (x_{t−1}, y_{t−1})
    gp_.array() = 1.0 - y_prev_.array().square();
    mu_hist_[now].noalias() = model_->My().transpose() * xi_;
    mu_hist_[now].array() *= gp_.array();
    x_hist_[now] = x_prev_;
    e_hist_[now] = mean_error_;
    ++updates_;
    if (updates_ >= static_cast<std::int64_t>(slots)) {
      gain_ = e_hist_[then] - mean_error_;  // D_t = ⟨E_{t−θ}⟩ − ⟨E_t⟩
      const double f = p_.explore ? 1.0 / (std::abs(gain_) + p_.delta) : 1.0;
      const double e = f * p_.eps_c;
      const Eigen::VectorXd& mu_t = mu_hist_[now];
      const Eigen::VectorXd& mu_o = mu_hist_[then];
      const Eigen::VectorXd& x_t = x_hist_[now];
      const Eigen::VectorXd& x_o = x_hist_[then];
      // ascent on D (docs/equations.md sign): ΔC = f ε (μ_t x_{t−1}ᵀ − μ_{t−θ} x_{t−θ−1}ᵀ), Δh = f ε (μ_t − μ_{t−θ})
      for (Eigen::Index j = 0; j < C_.cols(); ++j)
        for (Eigen::Index i = 0; i < C_.rows(); ++i)
          C_(i, j) += Clip(e * (mu_t(i) * x_t(j) - mu_o(i) * x_o(j)), p_.clip_c);
      for (Eigen::Index i = 0; i < h_.rows(); ++i) h_(i, 0) += Clip(e * (mu_t(i) - mu_o(i)), p_.clip_c);
    }
    model_->Learn(x_prev_, y_prev_, x, xi_);
  }
  if (y.size() != p_.m) y.resize(p_.m);
  y.noalias() = C_ * x;
  y += h_.col(0);
  y.array() = y.array().tanh();
  model_->Predict(x, y, xhat_next_);
  x_prev_ = x;
  y_prev_ = y;
  have_prev_ = true;
}

std::vector<NamedMatrix> CuriosityController::Parameters() const {
  std::vector<NamedMatrix> out{{"controller/C", &C_}, {"controller/h", &h_}};
  for (const NamedMatrix& nm : model_->Parameters()) out.push_back(nm);
  return out;
}

bool CuriosityController::Finite() const {
  return C_.allFinite() && h_.allFinite() && model_->Finite() && y_prev_.allFinite() && xhat_next_.allFinite() &&
         std::isfinite(gain_);
}

}  // namespace homeo::learners
