// Homeokinetic controller with linear motor-space model (thesis Sec 3.2.3), rules per ERRATA.md.

#include "homeo/learners/homeokinetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace homeo::learners {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Clips v to ±limit; limit 0 (or negative) means no clipping (ERRATA, LpzRobots regularisation).
double Clip(double v, double limit) { return limit > 0.0 ? std::clamp(v, -limit, limit) : v; }

// Workspaces of the gradient computation; all must be sized (m, n×m, n×n, n) before the call.
struct GradientWork {
  VectorXd& ym;    // m
  VectorXd& gp;    // m
  MatrixXd& ag;    // n×m
  MatrixXd& gram;  // n×n
  VectorXd& tmp_n; // n
  Eigen::LDLT<MatrixXd>& ldlt;
};

// Unclipped, unscaled controller gradient step; writes sig (L, xi, eta, chi, mu, zeta, tle),
// dC (m×n) and dh (m). Does no heap allocation when every output is already sized.
void GradientInto(const MatrixXd& C, const Eigen::Ref<const VectorXd>& h, const MatrixXd& A,
                  const MatrixXd* S, const Eigen::Ref<const VectorXd>& x,
                  const Eigen::Ref<const VectorXd>& xi, double eps_c, double lambda,
                  GradientWork& w, HomeokineticSignals& sig, MatrixXd& dC, VectorXd& dh) {
  // y = g(z), z = C x + h (thesis eq 3.18 and the definition below eq 3.22)
  w.ym.noalias() = C * x;
  w.ym += h;
  w.ym.array() = w.ym.array().tanh();
  // G' = diag(1 − y²) for g = tanh (thesis eq 3.22)
  w.gp.array() = 1.0 - w.ym.array().square();
  // L = A G' C (+ S for the extended model) (thesis eq 3.21, ERRATA "Jacobian")
  w.ag.noalias() = A * w.gp.asDiagonal();
  sig.L.noalias() = w.ag * C;
  if (S != nullptr) sig.L += *S;
  // L Lᵀ + λI, the regularised Gram matrix of the pseudo-inverse (ERRATA regularisation)
  w.gram.noalias() = sig.L * sig.L.transpose();
  w.gram.diagonal().array() += lambda;
  w.ldlt.compute(w.gram);
  if (sig.xi.data() != xi.data()) sig.xi = xi;
  // η = L⁺ξ = Lᵀ(LLᵀ + λI)⁻¹ ξ (thesis eq 3.12 with the pseudo-inverse of ERRATA)
  w.tmp_n = w.ldlt.solve(xi);
  sig.eta.noalias() = sig.L.transpose() * w.tmp_n;
  // χ = (Lᵀ)⁺η = (LLᵀ + λI)⁻¹ L η (thesis eq 3.15)
  w.tmp_n.noalias() = sig.L * sig.eta;
  sig.chi = w.ldlt.solve(w.tmp_n);
  // μ = G' Aᵀ χ (thesis eq 3.23)
  sig.mu.noalias() = A.transpose() * sig.chi;
  sig.mu.array() *= w.gp.array();
  // ζ = C η (thesis eq 3.26 without the stray r, ERRATA)
  sig.zeta.noalias() = C * sig.eta;
  // E = ηᵀη, the time-loop error (thesis eq 3.13)
  sig.tle = sig.eta.squaredNorm();
  // −2 μ ⊙ ζ ⊙ y, the G'' term (thesis eq 3.25, sign and indices per ERRATA); ym reused
  w.ym.array() *= -2.0 * sig.mu.array() * sig.zeta.array();
  // ΔC = ε_C (μ ηᵀ − 2 (μ ⊙ ζ ⊙ y) xᵀ) (thesis eq 3.27 as corrected in ERRATA)
  dC.noalias() = sig.mu * sig.eta.transpose();
  dC.noalias() += w.ym * x.transpose();
  dC *= eps_c;
  // Δh = −2 ε_C (μ ⊙ ζ ⊙ y) (thesis eq 3.28 as corrected in ERRATA)
  dh = eps_c * w.ym;
}

const HomeokineticParams& Validated(const HomeokineticParams& p) {
  if (p.n < 1 || p.m < 1) {
    throw std::invalid_argument("HomeokineticController: n and m must be >= 1 (got n=" +
                                std::to_string(p.n) + ", m=" + std::to_string(p.m) + ")");
  }
  if (!(p.pinv_lambda >= 0.0)) {
    throw std::invalid_argument("HomeokineticController: pinv_lambda must be >= 0");
  }
  return p;
}

}  // namespace

HomeokineticController::HomeokineticController(const HomeokineticParams& p)
    : p_(Validated(p)),
      pred_error_(std::numeric_limits<double>::quiet_NaN()),
      ldlt_(p_.n) {  // constructed in place: a copied, never-computed LDLT reads an unset m_info
  const Eigen::Index n = p_.n;
  const Eigen::Index m = p_.m;
  // C₀ = c_init · I, h₀ = h_init · 1, A₀ = a_init · I, b₀ = b_init · 1, S₀ = s_init · I (ERRATA)
  C_ = p_.c_init * MatrixXd::Identity(m, n);
  h_ = MatrixXd::Constant(m, 1, p_.h_init);
  A_ = p_.a_init * MatrixXd::Identity(n, m);
  b_ = MatrixXd::Constant(n, 1, p_.b_init);
  S_ = p_.extended ? MatrixXd(p_.s_init * MatrixXd::Identity(n, n)) : MatrixXd::Zero(n, n);
  x_prev_ = VectorXd::Zero(n);
  y_prev_ = VectorXd::Zero(m);
  xhat_next_ = b_.col(0);  // prediction for y = 0, x = 0 until the first Step

  sig_.L = MatrixXd::Zero(n, n);
  sig_.xi = VectorXd::Zero(n);
  sig_.eta = VectorXd::Zero(n);
  sig_.chi = VectorXd::Zero(n);
  sig_.mu = VectorXd::Zero(m);
  sig_.zeta = VectorXd::Zero(m);
  sig_.tle = 0.0;

  dC_ = MatrixXd::Zero(m, n);
  dh_ = VectorXd::Zero(m);
  ym_ = VectorXd::Zero(m);
  gp_ = VectorXd::Zero(m);
  ag_ = MatrixXd::Zero(n, m);
  gram_ = MatrixXd::Identity(n, n);
  tmp_n_ = VectorXd::Zero(n);
  ldlt_.compute(gram_);  // sizes the factorisation's internal buffers once
}

void HomeokineticController::ControllerGradient(const MatrixXd& C, const VectorXd& h,
                                                const MatrixXd& A, const MatrixXd* S,
                                                const VectorXd& x, const VectorXd& xi,
                                                double eps_c, double lambda, MatrixXd& dC,
                                                VectorXd& dh, HomeokineticSignals* sig) {
  const Eigen::Index m = C.rows();
  const Eigen::Index n = C.cols();
  if (h.size() != m || A.rows() != n || A.cols() != m || x.size() != n || xi.size() != n ||
      (S != nullptr && (S->rows() != n || S->cols() != n))) {
    throw std::invalid_argument("HomeokineticController::ControllerGradient: size mismatch");
  }
  VectorXd ym(m), gp(m), tmp_n(n);
  MatrixXd ag(n, m), gram(n, n);
  Eigen::LDLT<MatrixXd> ldlt(n);
  GradientWork w{ym, gp, ag, gram, tmp_n, ldlt};
  HomeokineticSignals local;
  HomeokineticSignals& s = sig != nullptr ? *sig : local;
  s.L.resize(n, n);
  s.xi.resize(n);
  s.eta.resize(n);
  s.chi.resize(n);
  s.mu.resize(m);
  s.zeta.resize(m);
  dC.resize(m, n);
  dh.resize(m);
  GradientInto(C, h, A, S, x, xi, eps_c, lambda, w, s, dC, dh);
}

void HomeokineticController::Step(const VectorXd& x, VectorXd& y) {
  if (x.size() != p_.n) {
    throw std::invalid_argument("HomeokineticController::Step: sensor vector has size " +
                                std::to_string(x.size()) + ", expected " + std::to_string(p_.n));
  }
  if (have_prev_) {
    // ξ_t = x_t − x̂_t, E_pred = ξᵀξ (thesis eq 3.29)
    sig_.xi.noalias() = x - xhat_next_;
    pred_error_ = sig_.xi.squaredNorm();

    // Controller update first, at (x_{t−1}, z_{t−1} = C x_{t−1} + h) with the old model.
    GradientWork w{ym_, gp_, ag_, gram_, tmp_n_, ldlt_};
    GradientInto(C_, h_.col(0), A_, p_.extended ? &S_ : nullptr, x_prev_, sig_.xi, p_.eps_c,
                 p_.pinv_lambda, w, sig_, dC_, dh_);
    if (p_.eps_c != 0.0) {
      // optional logarithmic error: scale by 0.1 / (ηᵀη + 0.001) (ERRATA regularisation)
      const double scale = p_.log_error ? 0.1 / (sig_.tle + 0.001) : 1.0;
      // C ← C + clip(ΔC) (thesis eq 3.27, element clip per ERRATA)
      for (Eigen::Index j = 0; j < C_.cols(); ++j) {
        for (Eigen::Index i = 0; i < C_.rows(); ++i) C_(i, j) += Clip(scale * dC_(i, j), p_.clip_c);
      }
      // h ← h + clip(Δh) (thesis eq 3.28, element clip per ERRATA)
      if (p_.learn_bias) {
        for (Eigen::Index i = 0; i < h_.rows(); ++i) h_(i, 0) += Clip(scale * dh_(i), p_.clip_c);
      }
    }

    if (p_.eps_a != 0.0) {
      const double ea = p_.eps_a;
      const VectorXd& xi = sig_.xi;
      // ΔA = ε_A ξ y_{t−1}ᵀ (thesis eq 3.31, ERRATA)
      for (Eigen::Index j = 0; j < A_.cols(); ++j) {
        for (Eigen::Index i = 0; i < A_.rows(); ++i) {
          A_(i, j) += Clip(ea * xi(i) * y_prev_(j), p_.clip_a);
        }
      }
      // Δb = ε_A ξ (thesis eq 3.32, ERRATA)
      for (Eigen::Index i = 0; i < b_.rows(); ++i) b_(i, 0) += Clip(ea * xi(i), p_.clip_a);
      // ΔS = ε_A ξ x_{t−1}ᵀ (extended model, ERRATA)
      if (p_.extended) {
        for (Eigen::Index j = 0; j < S_.cols(); ++j) {
          for (Eigen::Index i = 0; i < S_.rows(); ++i) {
            S_(i, j) += Clip(ea * xi(i) * x_prev_(j), p_.clip_a);
          }
        }
      }
    }
  } else {
    pred_error_ = std::numeric_limits<double>::quiet_NaN();
  }

  // y_t = g(C x_t + h) (thesis eq 3.18)
  if (y.size() != p_.m) y.resize(p_.m);
  y.noalias() = C_ * x;
  y += h_.col(0);
  y.array() = y.array().tanh();
  // x̂_{t+1} = A y_t + b (+ S x_t) (thesis eq 3.19, extended model per ERRATA)
  xhat_next_.noalias() = A_ * y;
  xhat_next_ += b_.col(0);
  if (p_.extended) xhat_next_.noalias() += S_ * x;

  x_prev_ = x;
  y_prev_ = y;
  have_prev_ = true;
}

std::vector<NamedMatrix> HomeokineticController::Parameters() const {
  std::vector<NamedMatrix> out{{"controller/C", &C_},
                               {"controller/h", &h_},
                               {"model/A", &A_},
                               {"model/b", &b_}};
  if (p_.extended) out.push_back({"model/S", &S_});
  return out;
}

bool HomeokineticController::Finite() const {
  return C_.allFinite() && h_.allFinite() && A_.allFinite() && b_.allFinite() && S_.allFinite() &&
         y_prev_.allFinite() && xhat_next_.allFinite();
}

}  // namespace homeo::learners
