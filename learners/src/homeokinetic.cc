// Homeokinetic controller with linear motor-space model (thesis Sec 3.2.3), rules per docs/equations.md.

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

// Clips v to ±limit; limit 0 (or negative) means no clipping (docs/equations.md, LpzRobots regularisation).
double Clip(double v, double limit) { return limit > 0.0 ? std::clamp(v, -limit, limit) : v; }

// Workspaces of the gradient computation; all must be sized (m, m, n×m, n×n, n, m) before the call.
struct GradientWork {
  VectorXd& ym;     // m
  VectorXd& gp;     // m
  MatrixXd& ag;     // n×m
  MatrixXd& gram;   // n×n
  VectorXd& tmp_n;  // n
  VectorXd& tmp_m;  // m
  Eigen::LDLT<MatrixXd>& ldlt;
};

// Unclipped, unscaled controller gradient step for the map with Jacobians M_y (n×m) and M_x
// (n×n or null) at (x, y = tanh(Cx + h)); `curved` supplies the model's curvature term τ (null:
// none). Writes sig (L, xi, eta, chi, mu, zeta, tau, tle), dC (m×n) and dh (m). No heap
// allocation when every output is already sized.
void GradientInto(const MatrixXd& C, const Eigen::Ref<const VectorXd>& h, const MatrixXd& My, const MatrixXd* Mx,
                  const ForwardModel* curved, const Eigen::Ref<const VectorXd>& x, const Eigen::Ref<const VectorXd>& xi,
                  double eps_c, double lambda, GradientWork& w, HomeokineticSignals& sig, MatrixXd& dC, VectorXd& dh) {
  // y = g(z), z = C x + h (thesis eq 3.18 and the definition below eq 3.22)
  w.ym.noalias() = C * x;
  w.ym += h;
  w.ym.array() = w.ym.array().tanh();
  // G' = diag(1 − y²) for g = tanh (thesis eq 3.22)
  w.gp.array() = 1.0 - w.ym.array().square();
  // L = M_y G' C + M_x; linear model: A G' C (+ S) (thesis eq 3.21, docs/equations.md "Jacobian")
  w.ag.noalias() = My * w.gp.asDiagonal();
  sig.L.noalias() = w.ag * C;
  if (Mx != nullptr) sig.L += *Mx;
  // L Lᵀ + λI, the regularised Gram matrix of the pseudo-inverse (docs/equations.md regularisation)
  w.gram.noalias() = sig.L * sig.L.transpose();
  w.gram.diagonal().array() += lambda;
  w.ldlt.compute(w.gram);
  if (sig.xi.data() != xi.data()) sig.xi = xi;
  // η = L⁺ξ = Lᵀ(LLᵀ + λI)⁻¹ ξ (thesis eq 3.12 with the pseudo-inverse of docs/equations.md)
  w.tmp_n = w.ldlt.solve(xi);
  sig.eta.noalias() = sig.L.transpose() * w.tmp_n;
  // χ = (Lᵀ)⁺η = (LLᵀ + λI)⁻¹ L η (thesis eq 3.15)
  w.tmp_n.noalias() = sig.L * sig.eta;
  sig.chi = w.ldlt.solve(w.tmp_n);
  // μ = G' M_yᵀ χ (thesis eq 3.23)
  sig.mu.noalias() = My.transpose() * sig.chi;
  sig.mu.array() *= w.gp.array();
  // ζ = C η (thesis eq 3.26 without the stray r, docs/equations.md)
  sig.zeta.noalias() = C * sig.eta;
  // E = ηᵀη, the time-loop error (thesis eq 3.13)
  sig.tle = sig.eta.squaredNorm();
  // The model's curvature: τ_k = χᵀ (∂M_x/∂y_k) η + χᵀ (∂M_y/∂y_k) G'ζ (the ∂D'/∂C term of
  // thesis eqs 4.18/4.19 that docs/equations.md says the printed rule drops; zero for motor-space models).
  if (curved != nullptr) {
    w.tmp_m.array() = w.gp.array() * sig.zeta.array();
    curved->Curvature(sig.chi, sig.eta, w.tmp_m, sig.tau);
  } else {
    sig.tau.setZero();
  }
  // −2 μ ⊙ ζ ⊙ y + G' τ: the G'' term (thesis eq 3.25, sign and indices per docs/equations.md) and the
  // curvature term, both per unit of x in ΔC; ym reused
  w.ym.array() *= -2.0 * sig.mu.array() * sig.zeta.array();
  if (curved != nullptr) w.ym.array() += w.gp.array() * sig.tau.array();
  // ΔC = ε_C (μ ηᵀ − 2 (μ ⊙ ζ ⊙ y) xᵀ [+ (G'τ) xᵀ]) (thesis eq 3.27 as corrected in docs/equations.md)
  dC.noalias() = sig.mu * sig.eta.transpose();
  dC.noalias() += w.ym * x.transpose();
  dC *= eps_c;
  // Δh = ε_C (−2 μ ⊙ ζ ⊙ y [+ G'τ]) (thesis eq 3.28 as corrected in docs/equations.md)
  dh = eps_c * w.ym;
}

// GradientInto with freshly sized workspaces and outputs (tests and one-off callers; Step keeps
// its own preallocated ones).
void GradientAllocating(const MatrixXd& C, const VectorXd& h, const MatrixXd& My, const MatrixXd* Mx,
                        const ForwardModel* curved, const VectorXd& x, const VectorXd& xi, double eps_c, double lambda,
                        MatrixXd& dC, VectorXd& dh, HomeokineticSignals* sig) {
  const Eigen::Index m = C.rows(), n = C.cols();
  VectorXd ym(m), gp(m), tmp_n(n), tmp_m(m);
  MatrixXd ag(n, m), gram(n, n);
  Eigen::LDLT<MatrixXd> ldlt(n);
  GradientWork w{ym, gp, ag, gram, tmp_n, tmp_m, ldlt};
  HomeokineticSignals local;
  HomeokineticSignals& s = sig != nullptr ? *sig : local;
  s.L.resize(n, n);
  s.xi.resize(n);
  s.eta.resize(n);
  s.chi.resize(n);
  s.mu.resize(m);
  s.zeta.resize(m);
  s.tau.resize(m);
  dC.resize(m, n);
  dh.resize(m);
  GradientInto(C, h, My, Mx, curved, x, xi, eps_c, lambda, w, s, dC, dh);
}

const HomeokineticParams& Validated(const HomeokineticParams& p) {
  if (p.n < 1 || p.m < 1) {
    throw std::invalid_argument("HomeokineticController: n and m must be >= 1 (got n=" + std::to_string(p.n) +
                                ", m=" + std::to_string(p.m) + ")");
  }
  if (!(p.pinv_lambda >= 0.0)) {
    throw std::invalid_argument("HomeokineticController: pinv_lambda must be >= 0");
  }
  if (!(p.cause_aware >= 0.0) || !(p.damping >= 0.0) || p.learn_start_steps < 0) {
    throw std::invalid_argument("HomeokineticController: cause_aware, damping and learn_start must be >= 0");
  }
  return p;
}

}  // namespace

HomeokineticController::HomeokineticController(const HomeokineticParams& p)
    : HomeokineticController(p, MakeLinearModel(Validated(p).Linear(), p.n, p.m)) {}

HomeokineticController::HomeokineticController(const HomeokineticParams& p, std::unique_ptr<ForwardModel> model)
    : p_(Validated(p)),
      model_(std::move(model)),
      pred_error_(std::numeric_limits<double>::quiet_NaN()),
      ldlt_(p_.n),  // constructed in place: a copied, never-computed LDLT reads an unset m_info
      ldlt_m_(p_.m) {
  if (!model_ || model_->n() != p_.n || model_->m() != p_.m)
    throw std::invalid_argument("HomeokineticController: the model's n and m must match the controller's");
  const Eigen::Index n = p_.n;
  const Eigen::Index m = p_.m;
  // C₀ = c_init · I, h₀ = h_init · 1 (docs/equations.md)
  C_ = p_.c_init * MatrixXd::Identity(m, n);
  h_ = MatrixXd::Constant(m, 1, p_.h_init);
  S_zero_ = MatrixXd::Zero(n, n);
  x_prev_ = VectorXd::Zero(n);
  y_prev_ = VectorXd::Zero(m);
  xhat_next_ = VectorXd::Zero(n);
  model_->Map(x_prev_, y_prev_, xhat_next_);  // prediction for x = y = 0 until the first Step

  sig_.L = MatrixXd::Zero(n, n);
  sig_.xi = VectorXd::Zero(n);
  sig_.eta = VectorXd::Zero(n);
  sig_.chi = VectorXd::Zero(n);
  sig_.mu = VectorXd::Zero(m);
  sig_.zeta = VectorXd::Zero(m);
  sig_.tau = VectorXd::Zero(m);
  sig_.tle = 0.0;

  dC_ = MatrixXd::Zero(m, n);
  dh_ = VectorXd::Zero(m);
  ym_ = VectorXd::Zero(m);
  gp_ = VectorXd::Zero(m);
  tmp_m_ = VectorXd::Zero(m);
  ag_ = MatrixXd::Zero(n, m);
  gram_ = MatrixXd::Identity(n, n);
  tmp_n_ = VectorXd::Zero(n);
  ldlt_.compute(gram_);  // sizes the factorisation's internal buffers once
  yhat_ = VectorXd::Zero(m);
  gram_m_ = MatrixXd::Identity(m, m);
  ldlt_m_.compute(gram_m_);
}

const MatrixXd& HomeokineticController::ModelMatrix(const char* name) const {
  for (const NamedMatrix& nm : model_->Parameters())
    if (nm.name == name) return *nm.value;
  throw std::logic_error(std::string("HomeokineticController: the model has no ") + name);
}

const MatrixXd& HomeokineticController::S() const {
  for (const NamedMatrix& nm : model_->Parameters())
    if (nm.name == "model/S") return *nm.value;
  return S_zero_;
}

void HomeokineticController::ControllerGradient(const MatrixXd& C, const VectorXd& h, const MatrixXd& A,
                                                const MatrixXd* S, const VectorXd& x, const VectorXd& xi, double eps_c,
                                                double lambda, MatrixXd& dC, VectorXd& dh, HomeokineticSignals* sig) {
  const Eigen::Index m = C.rows();
  const Eigen::Index n = C.cols();
  if (h.size() != m || A.rows() != n || A.cols() != m || x.size() != n || xi.size() != n ||
      (S != nullptr && (S->rows() != n || S->cols() != n))) {
    throw std::invalid_argument("HomeokineticController::ControllerGradient: size mismatch");
  }
  GradientAllocating(C, h, A, S, nullptr, x, xi, eps_c, lambda, dC, dh, sig);
}

void HomeokineticController::ModelGradient(const MatrixXd& C, const VectorXd& h, ForwardModel& model, const VectorXd& x,
                                           const VectorXd& xi, double eps_c, double lambda, MatrixXd& dC, VectorXd& dh,
                                           HomeokineticSignals* sig) {
  const Eigen::Index m = C.rows(), n = C.cols();
  if (h.size() != m || x.size() != n || xi.size() != n || model.n() != n || model.m() != m)
    throw std::invalid_argument("HomeokineticController::ModelGradient: size mismatch");
  const VectorXd y = (C * x + h).array().tanh().matrix();
  model.Linearise(x, y);
  GradientAllocating(C, h, model.My(), model.Mx(), model.Curved() ? &model : nullptr, x, xi, eps_c, lambda, dC, dh,
                     sig);
}

void HomeokineticController::Step(const VectorXd& x, VectorXd& y) {
  if (x.size() != p_.n) {
    throw std::invalid_argument("HomeokineticController::Step: sensor vector has size " + std::to_string(x.size()) +
                                ", expected " + std::to_string(p_.n));
  }
  // learning starts once learn_start_steps control steps have passed (this Step is at step index steps_)
  const bool learning = steps_ >= p_.learn_start_steps;
  ++steps_;
  if (have_prev_) {
    // ξ_t = x_t − x̂_t, E_pred = ξᵀξ (thesis eq 3.7)
    sig_.xi.noalias() = x - xhat_next_;
    pred_error_ = sig_.xi.squaredNorm();

    // Controller update first, at (x_{t−1}, z_{t−1} = C x_{t−1} + h) with the old model, which
    // is linearised there (its last Predict).
    GradientWork w{ym_, gp_, ag_, gram_, tmp_n_, tmp_m_, ldlt_};
    GradientInto(C_, h_.col(0), model_->My(), model_->Mx(), model_->Curved() ? model_.get() : nullptr, x_prev_, sig_.xi,
                 p_.eps_c, p_.pinv_lambda, w, sig_, dC_, dh_);
    have_update_ = true;
    if (learning && p_.eps_c != 0.0) {
      // optional logarithmic error: scale by 0.1 / (ηᵀη + 0.001) (docs/equations.md regularisation)
      const double scale = p_.log_error ? 0.1 / (sig_.tle + 0.001) : 1.0;
      // C ← C + clip(ΔC) (thesis eq 3.27, element clip per docs/equations.md)
      for (Eigen::Index j = 0; j < C_.cols(); ++j) {
        for (Eigen::Index i = 0; i < C_.rows(); ++i) C_(i, j) += Clip(scale * dC_(i, j), p_.clip_c);
      }
      // h ← h + clip(Δh) (thesis eq 3.28, element clip per docs/equations.md)
      if (p_.learn_bias) {
        for (Eigen::Index i = 0; i < h_.rows(); ++i) h_(i, 0) += Clip(scale * dh_(i), p_.clip_c);
      }
      // controller damping (docs/equations.md "Damping"): C drifts towards c_native·I with the cube of the deviation
      if (p_.damping > 0.0) {
        for (Eigen::Index j = 0; j < C_.cols(); ++j)
          for (Eigen::Index i = 0; i < C_.rows(); ++i) {
            const double dev = (i == j ? p_.c_native : 0.0) - C_(i, j);
            C_(i, j) += Clip(p_.damping * dev * dev * dev, p_.clip_c);
          }
      }
    }
    if (learning) {
      // The model learns from the transition (x_{t−1}, y_{t−1}) → x_t; cause-aware (docs/equations.md): from
      // ŷ = y_{t−1} + c·M_y⁺ξ, the motor command that would have explained the observed sensors.
      if (p_.cause_aware > 0.0) {
        const MatrixXd& My = model_->My();
        gram_m_.noalias() = My.transpose() * My;
        gram_m_.diagonal().array() += p_.pinv_lambda;
        ldlt_m_.compute(gram_m_);
        tmp_m_.noalias() = My.transpose() * sig_.xi;
        yhat_ = ldlt_m_.solve(tmp_m_);
        yhat_ = y_prev_ + p_.cause_aware * yhat_;
        model_->Learn(x_prev_, yhat_, x, sig_.xi);
      } else {
        model_->Learn(x_prev_, y_prev_, x, sig_.xi);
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
  // x̂_{t+1} = M(x_t, y_t) (thesis eq 3.19 for the linear model)
  model_->Predict(x, y, xhat_next_);

  x_prev_ = x;
  y_prev_ = y;
  have_prev_ = true;
}

std::vector<NamedMatrix> HomeokineticController::Parameters() const {
  std::vector<NamedMatrix> out{{"controller/C", &C_}, {"controller/h", &h_}};
  for (const NamedMatrix& nm : model_->Parameters()) out.push_back(nm);
  return out;
}

bool HomeokineticController::Finite() const {
  return C_.allFinite() && h_.allFinite() && model_->Finite() && y_prev_.allFinite() && xhat_next_.allFinite();
}

}  // namespace homeo::learners
