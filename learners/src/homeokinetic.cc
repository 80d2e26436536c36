// Homeokinetic controller with linear motor-space model (thesis Sec 3.2.3), rules per docs/equations.md.

#include "homeo/learners/homeokinetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace homeo::learners {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Inlined into each DirectKernel<kN, kM>, so that its sizes reach the loops as constants.
#if defined(__GNUC__)
#define HOMEO_INLINE inline __attribute__((always_inline))
#else
#define HOMEO_INLINE inline
#endif

// v clipped to ±limit (limit > 0; docs/equations.md, LpzRobots regularisation), without branches: the value
// std::clamp(v, −limit, limit) gives, NaN kept.
inline double ClipTo(double v, double limit) { return std::min(std::max(v, -limit), limit); }

// The controller's arithmetic for one (n, m): the gradient of the time-loop error, the clipped
// update of C and h, the cause-aware model target and the output y = tanh(C x + h). DirectKernel
// runs it (docs/performance.md "Controller step"); EigenKernel, the implementation up to
// homeo-model-4, is kept as the reference it is tested and benchmarked against.
}  // namespace

class HomeokineticKernel {
 public:
  virtual ~HomeokineticKernel() = default;
  /// Unclipped, unscaled step (dC m×n, dh m) at (x, y = tanh(Cx + h)) for the map with Jacobians
  /// M_y (n×m) and M_x (n×n or null); `curved` supplies the model's curvature τ (null: none). y may
  /// be given (it must then equal tanh(Cx + h)) or null (computed). Writes sig (L, xi, eta, chi, mu,
  /// zeta, tau, tle); every output must be sized.
  virtual void Gradient(const MatrixXd& C, const MatrixXd& h, const MatrixXd& My, const MatrixXd* Mx,
                        const ForwardModel* curved, const VectorXd& x, const VectorXd* y, const VectorXd& xi,
                        double eps_c, double lambda, HomeokineticSignals& sig, MatrixXd& dC, VectorXd& dh) = 0;
  /// C += clip(scale·dC), h += clip(scale·dh) (when learning the bias), then the damping towards c_native·I.
  virtual void Update(const HomeokineticParams& p, double scale, const MatrixXd& dC, const VectorXd& dh, MatrixXd& C,
                      MatrixXd& h) const = 0;
  /// ŷ = y + c·M_y⁺ξ with M_y⁺ξ = (M_yᵀM_y + λI)⁻¹M_yᵀξ, the cause-aware model target (docs/equations.md).
  virtual void CauseAware(const MatrixXd& My, const VectorXd& xi, double lambda, double c, const VectorXd& y,
                          VectorXd& yhat) = 0;
  /// y = tanh(C x + h).
  virtual void Output(const MatrixXd& C, const MatrixXd& h, const VectorXd& x, VectorXd& y) const = 0;
};

namespace {

// The kernel in Eigen's dynamic-size expressions: the implementation up to homeo-model-4, kept as
// the reference DirectKernel is tested and benchmarked against (direct_kernel = false).
class EigenKernel final : public HomeokineticKernel {
  static constexpr int N = Eigen::Dynamic, M = Eigen::Dynamic;
  using MatMN = Eigen::Matrix<double, M, N>;
  using MatNM = Eigen::Matrix<double, N, M>;
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatMM = Eigen::Matrix<double, M, M>;
  using VecN = Eigen::Matrix<double, N, 1>;
  using VecM = Eigen::Matrix<double, M, 1>;
  template <class T>
  using In = Eigen::Map<const T>;
  template <class T>
  using Out = Eigen::Map<T>;

 public:
  EigenKernel(int n, int m) : n_(n), m_(m), ldlt_(n), ldlt_m_(m) {
    ym_.resize(m);
    gp_.resize(m);
    ag_.resize(n, m);
    gram_ = MatNN::Identity(n, n);
    tmp_n_.resize(n);
    tmp_m_ = VectorXd::Zero(m);
    ldlt_.compute(gram_);  // sizes the factorisation's internal buffers once
    gram_m_ = MatMM::Identity(m, m);
    tmp_mm_.resize(m);
    ldlt_m_.compute(gram_m_);
  }

  void Gradient(const MatrixXd& Cd, const MatrixXd& hd, const MatrixXd& Myd, const MatrixXd* Mxd,
                const ForwardModel* curved, const VectorXd& xd, const VectorXd* yd, const VectorXd& xid, double eps_c,
                double lambda, HomeokineticSignals& sig, MatrixXd& dCd, VectorXd& dhd) override {
    const Eigen::Index n = n_, m = m_;
    const In<MatMN> C(Cd.data(), m, n);
    const In<VecM> h(hd.data(), m);
    const In<MatNM> My(Myd.data(), n, m);
    const In<VecN> x(xd.data(), n), xi(xid.data(), n);
    Out<MatNN> L(sig.L.data(), n, n);
    Out<VecN> eta(sig.eta.data(), n), chi(sig.chi.data(), n);
    Out<VecM> mu(sig.mu.data(), m), zeta(sig.zeta.data(), m), tau(sig.tau.data(), m);
    Out<MatMN> dC(dCd.data(), m, n);
    Out<VecM> dh(dhd.data(), m);
    // y = g(z), z = C x + h (thesis eq 3.18 and the definition below eq 3.22); the caller's y when it has it
    if (yd != nullptr) {
      ym_ = In<VecM>(yd->data(), m);
    } else {
      ym_.noalias() = C * x;
      ym_ += h;
      ym_.array() = ym_.array().tanh();
    }
    // G' = diag(1 − y²) for g = tanh (thesis eq 3.22)
    gp_.array() = 1.0 - ym_.array().square();
    // L = M_y G' C + M_x; linear model: A G' C (+ S) (thesis eq 3.21, docs/equations.md "Jacobian")
    ag_.noalias() = My * gp_.asDiagonal();
    L.noalias() = ag_ * C;
    if (Mxd != nullptr) L += In<MatNN>(Mxd->data(), n, n);
    // L Lᵀ + λI, the regularised Gram matrix of the pseudo-inverse (docs/equations.md regularisation)
    gram_.noalias() = L * L.transpose();
    gram_.diagonal().array() += lambda;
    ldlt_.compute(gram_);
    if (sig.xi.data() != xid.data()) sig.xi = xid;
    // η = L⁺ξ = Lᵀ(LLᵀ + λI)⁻¹ ξ (thesis eq 3.12 with the pseudo-inverse of docs/equations.md)
    tmp_n_ = ldlt_.solve(xi);
    eta.noalias() = L.transpose() * tmp_n_;
    // χ = (Lᵀ)⁺η = (LLᵀ + λI)⁻¹ L η (thesis eq 3.15)
    tmp_n_.noalias() = L * eta;
    chi = ldlt_.solve(tmp_n_);
    // μ = G' M_yᵀ χ (thesis eq 3.23)
    mu.noalias() = My.transpose() * chi;
    mu.array() *= gp_.array();
    // ζ = C η (thesis eq 3.26 without the stray r, docs/equations.md)
    zeta.noalias() = C * eta;
    // E = ηᵀη, the time-loop error (thesis eq 3.13)
    sig.tle = eta.squaredNorm();
    // The model's curvature: τ_k = χᵀ (∂M_x/∂y_k) η + χᵀ (∂M_y/∂y_k) G'ζ (the ∂D'/∂C term of
    // thesis eqs 4.18/4.19 that docs/equations.md says the printed rule drops; zero for motor-space models).
    if (curved != nullptr) {
      Out<VecM>(tmp_m_.data(), m).array() = gp_.array() * zeta.array();
      curved->Curvature(sig.chi, sig.eta, tmp_m_, sig.tau);
    } else {
      tau.setZero();
    }
    // −2 μ ⊙ ζ ⊙ y + G' τ: the G'' term (thesis eq 3.25, sign and indices per docs/equations.md) and the
    // curvature term, both per unit of x in ΔC; ym reused
    ym_.array() *= -2.0 * mu.array() * zeta.array();
    if (curved != nullptr) ym_.array() += gp_.array() * tau.array();
    // ΔC = ε_C (μ ηᵀ − 2 (μ ⊙ ζ ⊙ y) xᵀ [+ (G'τ) xᵀ]) (thesis eq 3.27 as corrected in docs/equations.md)
    dC.noalias() = mu * eta.transpose();
    dC.noalias() += ym_ * x.transpose();
    dC *= eps_c;
    // Δh = ε_C (−2 μ ⊙ ζ ⊙ y [+ G'τ]) (thesis eq 3.28 as corrected in docs/equations.md)
    dh = eps_c * ym_;
  }

  void Update(const HomeokineticParams& p, double scale, const MatrixXd& dCd, const VectorXd& dhd, MatrixXd& Cd,
              MatrixXd& hd) const override {
    const Eigen::Index n = n_, m = m_;
    const In<MatMN> dC(dCd.data(), m, n);
    const In<VecM> dh(dhd.data(), m);
    Out<MatMN> C(Cd.data(), m, n);
    Out<VecM> h(hd.data(), m);
    // C ← C + clip(ΔC), h ← h + clip(Δh) (thesis eqs 3.27/3.28, element clip per docs/equations.md); the
    // limit test hoisted out of the loops, the clip itself branch-free (element results as Clip's)
    const double limit = p.clip_c;
    const bool clip = limit > 0.0;
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < m; ++i) {
        const double d = scale * dC(i, j);
        C(i, j) += clip ? ClipTo(d, limit) : d;
      }
    if (p.learn_bias)
      for (Eigen::Index i = 0; i < m; ++i) {
        const double d = scale * dh(i);
        h(i) += clip ? ClipTo(d, limit) : d;
      }
    // controller damping (docs/equations.md "Damping"): C drifts towards c_native·I with the cube of the deviation
    const double damping = p.damping, c_native = p.c_native;
    if (damping > 0.0)
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < m; ++i) {
          const double dev = (i == j ? c_native : 0.0) - C(i, j);
          const double d = damping * dev * dev * dev;
          C(i, j) += clip ? ClipTo(d, limit) : d;
        }
  }

  void CauseAware(const MatrixXd& Myd, const VectorXd& xid, double lambda, double c, const VectorXd& yd,
                  VectorXd& yhatd) override {
    const Eigen::Index n = n_, m = m_;
    const In<MatNM> My(Myd.data(), n, m);
    Out<VecM> yhat(yhatd.data(), m);
    gram_m_.noalias() = My.transpose() * My;
    gram_m_.diagonal().array() += lambda;
    ldlt_m_.compute(gram_m_);
    tmp_mm_.noalias() = My.transpose() * In<VecN>(xid.data(), n);
    yhat = ldlt_m_.solve(tmp_mm_);
    yhat = In<VecM>(yd.data(), m) + c * yhat;
  }

  void Output(const MatrixXd& Cd, const MatrixXd& hd, const VectorXd& xd, VectorXd& yd) const override {
    const Eigen::Index n = n_, m = m_;
    Out<VecM> y(yd.data(), m);
    y.noalias() = In<MatMN>(Cd.data(), m, n) * In<VecN>(xd.data(), n);
    y += In<VecM>(hd.data(), m);
    y.array() = y.array().tanh();
  }

 private:
  int n_, m_;
  VecM ym_;                  ///< y at the update point, then reused for μ ⊙ ζ ⊙ y
  VecM gp_;                  ///< diagonal of G' = 1 − y²
  MatNM ag_;                 ///< A G'
  MatNN gram_;               ///< L Lᵀ + λI
  VecN tmp_n_;               ///< scratch for the two solves
  VectorXd tmp_m_;           ///< G'ζ for the model's curvature (the model's interface takes a VectorXd)
  Eigen::LDLT<MatNN> ldlt_;  ///< factorisation of gram_
  // cause-aware model target
  MatMM gram_m_;               ///< M_yᵀM_y + λI
  VecM tmp_mm_;                ///< M_yᵀξ
  Eigen::LDLT<MatMM> ldlt_m_;  ///< factorisation of gram_m_
};

// The kernel in plain loops over preallocated column-major buffers, for any (n, m): no expression
// templates, no allocation, the small products written out in the order the data lie in memory,
// the Gram matrices (symmetric positive definite for λ > 0) factorised by Cholesky
// (docs/performance.md "Controller step"). For λ = 0, or when a pivot is not positive in floating
// point, it solves with Eigen's pivoting LDLT as EigenKernel does.
//
// kN, kM > 0 fix the sizes at compile time (the sphere's 3×3, the rover's 4×4, ...): the compiler
// then unrolls the short loops; the arithmetic and its order are the same as with run-time sizes
// (kN = kM = 0), so both give the same bits.
template <int kN, int kM>
class DirectKernel final : public HomeokineticKernel {
 public:
  DirectKernel(int n, int m)
      : n_(kN > 0 ? kN : n),
        m_(kM > 0 ? kM : m),
        gp_(m),
        g_(m),
        ag_(static_cast<std::size_t>(n) * m),
        gram_(static_cast<std::size_t>(n) * n),
        t_(n),
        u_(n),
        gram_m_(static_cast<std::size_t>(m) * m),
        t_m_(m),
        w_(VectorXd::Zero(m)),
        fallback_(MatrixXd::Identity(n, n)),
        fallback_m_(MatrixXd::Identity(m, m)),
        rhs_(VectorXd::Zero(n)),
        rhs_m_(VectorXd::Zero(m)),
        ldlt_(n),
        ldlt_m_(m) {
    ldlt_.compute(fallback_);  // sizes the fallback factorisations' buffers once
    ldlt_m_.compute(fallback_m_);
  }

  void Gradient(const MatrixXd& Cd, const MatrixXd& hd, const MatrixXd& Myd, const MatrixXd* Mxd,
                const ForwardModel* curved, const VectorXd& xd, const VectorXd* yd, const VectorXd& xid, double eps_c,
                double lambda, HomeokineticSignals& sig, MatrixXd& dCd, VectorXd& dhd) override {
    const int n = N(), m = M();
    const double* C = Cd.data();    // m×n
    const double* My = Myd.data();  // n×m
    const double* x = xd.data();
    double* L = sig.L.data();  // n×n
    double* eta = sig.eta.data();
    double* chi = sig.chi.data();
    double* mu = sig.mu.data();
    double* zeta = sig.zeta.data();
    double* y = g_.data();  // y, then reused for −2 μ ⊙ ζ ⊙ y (+ G'τ)
    // y = g(z), z = C x + h (thesis eq 3.18); the caller's y when it has it
    if (yd != nullptr) {
      std::copy_n(yd->data(), m, y);
    } else {
      Affine(C, x, hd.data(), m, n, y);
      for (int i = 0; i < m; ++i) y[i] = std::tanh(y[i]);
    }
    // G' = diag(1 − y²) (thesis eq 3.22)
    double* gp = gp_.data();
    for (int i = 0; i < m; ++i) gp[i] = 1.0 - y[i] * y[i];
    // L = M_y G' C + M_x (thesis eq 3.21): ag = M_y G', then L(:, j) = Σ_i ag(:, i) C(i, j)
    double* ag = ag_.data();
    for (int i = 0; i < m; ++i)
      for (int r = 0; r < n; ++r) ag[i * n + r] = My[i * n + r] * gp[i];
    for (int j = 0; j < n; ++j) {
      double* __restrict Lj = L + j * n;
      if (Mxd != nullptr) {
        std::copy_n(Mxd->data() + j * n, n, Lj);
      } else {
        std::fill_n(Lj, n, 0.0);
      }
      for (int i = 0; i < m; ++i) {
        const double c = C[j * m + i];
        const double* __restrict agi = ag + i * n;
        for (int r = 0; r < n; ++r) Lj[r] += agi[r] * c;
      }
    }
    // Γ = L Lᵀ + λI, lower triangle (docs/equations.md regularisation)
    double* gram = gram_.data();
    SymmetricProduct(L, n, n, lambda, gram);
    if (sig.xi.data() != xid.data()) sig.xi = xid;
    const double* xi = sig.xi.data();
    const bool cholesky = lambda > 0.0 && CholeskyInPlace(gram, n);
    if (!cholesky) FactorFallback(sig.L, lambda);
    // η = L⁺ξ = Lᵀ Γ⁻¹ ξ (thesis eq 3.12 with the pseudo-inverse of docs/equations.md)
    double* t = t_.data();
    Solve(cholesky, xi, t);
    TransposeTimes(L, n, n, t, eta);
    // χ = (Lᵀ)⁺η = Γ⁻¹ L η (thesis eq 3.15)
    double* u = u_.data();
    Times(L, n, n, eta, u);
    Solve(cholesky, u, chi);
    // μ = G' M_yᵀ χ (thesis eq 3.23)
    TransposeTimes(My, n, m, chi, mu);
    for (int i = 0; i < m; ++i) mu[i] *= gp[i];
    // ζ = C η (thesis eq 3.26 without the stray r, docs/equations.md)
    Times(C, m, n, eta, zeta);
    // E = ηᵀη, the time-loop error (thesis eq 3.13)
    double tle = 0.0;
    for (int r = 0; r < n; ++r) tle += eta[r] * eta[r];
    sig.tle = tle;
    // the model's curvature τ (see EigenKernel; zero for motor-space models)
    if (curved != nullptr) {
      for (int i = 0; i < m; ++i) w_[i] = gp[i] * zeta[i];
      curved->Curvature(sig.chi, sig.eta, w_, sig.tau);
    } else {
      sig.tau.setZero();
    }
    const double* tau = sig.tau.data();
    // g = −2 μ ⊙ ζ ⊙ y (+ G'τ) (thesis eq 3.25 as corrected in docs/equations.md)
    for (int i = 0; i < m; ++i) y[i] *= -2.0 * mu[i] * zeta[i];
    if (curved != nullptr)
      for (int i = 0; i < m; ++i) y[i] += gp[i] * tau[i];
    // ΔC = ε_C (μ ηᵀ + g xᵀ), Δh = ε_C g (thesis eqs 3.27/3.28 as corrected in docs/equations.md)
    double* dC = dCd.data();
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < m; ++i) dC[j * m + i] = eps_c * (mu[i] * eta[j] + y[i] * x[j]);
    double* dh = dhd.data();
    for (int i = 0; i < m; ++i) dh[i] = eps_c * y[i];
  }

  void Update(const HomeokineticParams& p, double scale, const MatrixXd& dCd, const VectorXd& dhd, MatrixXd& Cd,
              MatrixXd& hd) const override {
    const int n = N(), m = M();
    const double* dC = dCd.data();
    double* C = Cd.data();
    const double limit = p.clip_c, damping = p.damping, c_native = p.c_native;
    const bool clip = limit > 0.0;
    // C ← C + clip(ΔC), h ← h + clip(Δh) (thesis eqs 3.27/3.28, element clip per docs/equations.md)
    for (int k = 0; k < n * m; ++k) {
      const double d = scale * dC[k];
      C[k] += clip ? ClipTo(d, limit) : d;
    }
    if (p.learn_bias) {
      const double* dh = dhd.data();
      double* h = hd.data();
      for (int i = 0; i < m; ++i) {
        const double d = scale * dh[i];
        h[i] += clip ? ClipTo(d, limit) : d;
      }
    }
    // controller damping (docs/equations.md "Damping"): C drifts towards c_native·I with the cube of the deviation
    if (damping > 0.0)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < m; ++i) {
          const double dev = (i == j ? c_native : 0.0) - C[j * m + i];
          const double d = damping * dev * dev * dev;
          C[j * m + i] += clip ? ClipTo(d, limit) : d;
        }
  }

  void CauseAware(const MatrixXd& Myd, const VectorXd& xid, double lambda, double c, const VectorXd& yd,
                  VectorXd& yhatd) override {
    const int n = N(), m = M();
    const double* My = Myd.data();
    // (M_yᵀM_y + λI) t = M_yᵀξ, ŷ = y + c·t (docs/equations.md "cause-aware")
    double* gram = gram_m_.data();
    for (int j = 0; j < m; ++j)
      for (int i = j; i < m; ++i) {
        double s = 0.0;
        for (int r = 0; r < n; ++r) s += My[i * n + r] * My[j * n + r];
        gram[j * m + i] = s + (i == j ? lambda : 0.0);
      }
    double* t = t_m_.data();
    TransposeTimes(My, n, m, xid.data(), t);
    double* yhat = yhatd.data();
    if (lambda > 0.0 && CholeskyInPlace(gram, m)) {
      CholeskySolve(gram, m, t, yhat);
    } else {
      fallback_m_.noalias() = Myd.transpose() * Myd;
      fallback_m_.diagonal().array() += lambda;
      ldlt_m_.compute(fallback_m_);
      std::copy_n(t, m, rhs_m_.data());
      rhs_m_ = ldlt_m_.solve(rhs_m_);
      std::copy_n(rhs_m_.data(), m, yhat);
    }
    const double* y = yd.data();
    for (int i = 0; i < m; ++i) yhat[i] = y[i] + c * yhat[i];
  }

  void Output(const MatrixXd& Cd, const MatrixXd& hd, const VectorXd& xd, VectorXd& yd) const override {
    const int n = N(), m = M();
    double* y = yd.data();
    Affine(Cd.data(), xd.data(), hd.data(), m, n, y);
    for (int i = 0; i < m; ++i) y[i] = std::tanh(y[i]);
  }

 private:
  int N() const { return kN > 0 ? kN : n_; }
  int M() const { return kM > 0 ? kM : m_; }
  // out = A v + b for A rows×cols column-major.
  static HOMEO_INLINE void Affine(const double* __restrict A, const double* __restrict v, const double* __restrict b,
                                  int rows, int cols, double* __restrict out) {
    std::fill_n(out, rows, 0.0);
    for (int j = 0; j < cols; ++j) {
      const double vj = v[j];
      const double* Aj = A + j * rows;
      for (int i = 0; i < rows; ++i) out[i] += Aj[i] * vj;
    }
    for (int i = 0; i < rows; ++i) out[i] += b[i];
  }
  // out = A v.
  static HOMEO_INLINE void Times(const double* __restrict A, int rows, int cols, const double* __restrict v,
                                 double* __restrict out) {
    std::fill_n(out, rows, 0.0);
    for (int j = 0; j < cols; ++j) {
      const double vj = v[j];
      const double* Aj = A + j * rows;
      for (int i = 0; i < rows; ++i) out[i] += Aj[i] * vj;
    }
  }
  // out = Aᵀ v (out has cols entries).
  static HOMEO_INLINE void TransposeTimes(const double* __restrict A, int rows, int cols, const double* __restrict v,
                                          double* __restrict out) {
    for (int j = 0; j < cols; ++j) {
      const double* Aj = A + j * rows;
      double s = 0.0;
      for (int i = 0; i < rows; ++i) s += Aj[i] * v[i];
      out[j] = s;
    }
  }
  // The lower triangle of G = A Aᵀ + λI, A rows×cols column-major, G rows×rows.
  static HOMEO_INLINE void SymmetricProduct(const double* __restrict A, int rows, int cols, double lambda,
                                            double* __restrict G) {
    for (int s = 0; s < rows; ++s) {
      double* __restrict Gs = G + s * rows;
      std::fill_n(Gs + s, rows - s, 0.0);
      for (int j = 0; j < cols; ++j) {
        const double* Aj = A + j * rows;
        const double a = Aj[s];
        for (int r = s; r < rows; ++r) Gs[r] += Aj[r] * a;
      }
      Gs[s] += lambda;
    }
  }
  // Cholesky G = R Rᵀ of the lower triangle in place (R lower); false when a pivot is not positive
  // (or not a number), leaving G unusable.
  static HOMEO_INLINE bool CholeskyInPlace(double* G, int n) {
    for (int j = 0; j < n; ++j) {
      double* __restrict Gj = G + j * n;  // columns j and k < j do not overlap
      for (int k = 0; k < j; ++k) {
        const double* __restrict Gk = G + k * n;
        const double a = Gk[j];
        for (int r = j; r < n; ++r) Gj[r] -= Gk[r] * a;
      }
      const double d = Gj[j];
      if (!(d > 0.0)) return false;
      const double root = std::sqrt(d), inv = 1.0 / root;
      Gj[j] = root;
      for (int r = j + 1; r < n; ++r) Gj[r] *= inv;
    }
    return true;
  }
  // out = (R Rᵀ)⁻¹ b from the factor of CholeskyInPlace (out may not alias b).
  static HOMEO_INLINE void CholeskySolve(const double* __restrict R, int n, const double* __restrict b,
                                         double* __restrict out) {
    std::copy_n(b, n, out);
    for (int j = 0; j < n; ++j) {  // R z = b, forward, by columns
      const double* Rj = R + j * n;
      const double z = out[j] / Rj[j];
      out[j] = z;
      for (int r = j + 1; r < n; ++r) out[r] -= Rj[r] * z;
    }
    for (int j = n - 1; j >= 0; --j) {  // Rᵀ out = z, backward, by rows of Rᵀ (columns of R)
      const double* Rj = R + j * n;
      double s = out[j];
      for (int r = j + 1; r < n; ++r) s -= Rj[r] * out[r];
      out[j] = s / Rj[j];
    }
  }
  // The pivoting factorisation of L Lᵀ + λI, for λ = 0 or a failed Cholesky.
  void FactorFallback(const MatrixXd& L, double lambda) {
    fallback_.noalias() = L * L.transpose();
    fallback_.diagonal().array() += lambda;
    ldlt_.compute(fallback_);
  }
  HOMEO_INLINE void Solve(bool cholesky, const double* b, double* out) {
    if (cholesky) {
      CholeskySolve(gram_.data(), N(), b, out);
      return;
    }
    std::copy_n(b, N(), rhs_.data());
    rhs_ = ldlt_.solve(rhs_);
    std::copy_n(rhs_.data(), N(), out);
  }

  int n_, m_;
  std::vector<double> gp_, g_, ag_, gram_, t_, u_, gram_m_, t_m_;
  VectorXd w_;  ///< G'ζ for the model's curvature (the model's interface takes a VectorXd)
  MatrixXd fallback_, fallback_m_;
  VectorXd rhs_, rhs_m_;
  Eigen::LDLT<MatrixXd> ldlt_, ldlt_m_;
};

// The direct kernel (with its sizes compiled in for toy1d 1×1, pendulum 3×1, sphere 3×3, rover 4×4
// and the hexapod's 12×12), or with `direct` false the Eigen reference.
std::unique_ptr<HomeokineticKernel> MakeKernel(int n, int m, bool direct) {
  if (!direct) return std::make_unique<EigenKernel>(n, m);
  if (n == 1 && m == 1) return std::make_unique<DirectKernel<1, 1>>(n, m);
  if (n == 3 && m == 1) return std::make_unique<DirectKernel<3, 1>>(n, m);
  if (n == 3 && m == 3) return std::make_unique<DirectKernel<3, 3>>(n, m);
  if (n == 4 && m == 4) return std::make_unique<DirectKernel<4, 4>>(n, m);
  if (n == 12 && m == 12) return std::make_unique<DirectKernel<12, 12>>(n, m);
  return std::make_unique<DirectKernel<0, 0>>(n, m);
}

// The gradient with freshly sized outputs on the direct kernel (tests and one-off callers; Step
// keeps its own kernel and preallocated outputs).
void GradientAllocating(const MatrixXd& C, const VectorXd& h, const MatrixXd& My, const MatrixXd* Mx,
                        const ForwardModel* curved, const VectorXd& x, const VectorXd& xi, double eps_c, double lambda,
                        MatrixXd& dC, VectorXd& dh, HomeokineticSignals* sig) {
  const Eigen::Index m = C.rows(), n = C.cols();
  DirectKernel<0, 0> kernel(static_cast<int>(n), static_cast<int>(m));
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
  const MatrixXd hm = h;  // m×1
  kernel.Gradient(C, hm, My, Mx, curved, x, nullptr, xi, eps_c, lambda, s, dC, dh);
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
      kernel_(MakeKernel(p_.n, p_.m, p_.direct_kernel)) {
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
  yhat_ = VectorXd::Zero(m);
}

HomeokineticController::~HomeokineticController() = default;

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
    // y_{t−1} = tanh(C x_{t−1} + h) with this C and h: they have not changed since it was computed
    kernel_->Gradient(C_, h_, model_->My(), model_->Mx(), model_->Curved() ? model_.get() : nullptr, x_prev_, &y_prev_,
                      sig_.xi, p_.eps_c, p_.pinv_lambda, sig_, dC_, dh_);
    have_update_ = true;
    if (learning && p_.eps_c != 0.0) {
      // optional logarithmic error: scale by 0.1 / (ηᵀη + 0.001) (docs/equations.md regularisation)
      const double scale = p_.log_error ? 0.1 / (sig_.tle + 0.001) : 1.0;
      // C ← C + clip(ΔC), h ← h + clip(Δh), then the damping (thesis eqs 3.27/3.28, docs/equations.md)
      kernel_->Update(p_, scale, dC_, dh_, C_, h_);
    }
    if (learning) {
      // The model learns from the transition (x_{t−1}, y_{t−1}) → x_t; cause-aware (docs/equations.md): from
      // ŷ = y_{t−1} + c·M_y⁺ξ, the motor command that would have explained the observed sensors.
      if (p_.cause_aware > 0.0) {
        kernel_->CauseAware(model_->My(), sig_.xi, p_.pinv_lambda, p_.cause_aware, y_prev_, yhat_);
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
  kernel_->Output(C_, h_, x, y);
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

void HomeokineticController::VisitState(StateArchive& a) {
  // Not visited: p_ (configuration) and kernel_ (its buffers are scratch, written before they are read
  // in every call). dC_, dh_ and yhat_ are rewritten before use in every Step; visited anyway.
  a.Tag("homeokinetic");
  a(C_);
  a(h_);
  a(S_zero_);
  a(x_prev_);
  a(y_prev_);
  a(xhat_next_);
  a(have_prev_);
  a(steps_);
  a(have_update_);
  a(pred_error_);
  a(sig_.L);
  a(sig_.xi);
  a(sig_.eta);
  a(sig_.chi);
  a(sig_.mu);
  a(sig_.zeta);
  a(sig_.tau);
  a(sig_.tle);
  a(dC_);
  a(dh_);
  a(yhat_);
  model_->VisitState(a);
}

bool HomeokineticController::Finite() const {
  return C_.allFinite() && h_.allFinite() && model_->Finite() && y_prev_.allFinite() && xhat_next_.allFinite();
}

}  // namespace homeo::learners
