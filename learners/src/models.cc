// Forward models: linear (gradient descent), RLS, LWR, echo-state network and RTRL (thesis Ch. 3-4, docs/equations.md).

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>

#include "homeo/learners/model.h"

namespace homeo::learners {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// v clipped to ±limit, limit ≤ 0: not clipped. Branch-free in v (the value std::clamp gives, NaN kept).
double Clip(double v, double limit) { return limit > 0.0 ? std::min(std::max(v, -limit), limit) : v; }

// After loading a ring buffer's position and fill: both within its window, else the blob is refused.
void CheckRing(const StateArchive& a, int next, int count, int window, const char* who) {
  if (a.loading() && (count < 0 || count > window || next < 0 || next >= window))
    throw std::runtime_error(std::string(who) + ": loaded sample ring (next " + std::to_string(next) + ", count " +
                             std::to_string(count) + ") does not fit its window of " + std::to_string(window));
}

void CheckShape(int n, int m, const char* who) {
  if (n < 1 || m < 1)
    throw std::invalid_argument(std::string(who) + ": n and m must be >= 1 (got n=" + std::to_string(n) +
                                ", m=" + std::to_string(m) + ")");
}

// x̂ = A y + b (+ S x); ΔA = ε ξ yᵀ, Δb = ε ξ, ΔS = ε ξ xᵀ (thesis eqs 3.31/3.32, docs/equations.md).
class LinearModel final : public ForwardModel {
 public:
  LinearModel(const LinearModelParams& p, int n, int m) : p_(p), n_(n), m_(m) {
    CheckShape(n, m, "linear model");
    A_ = p_.a_init * MatrixXd::Identity(n, m);
    b_ = MatrixXd::Constant(n, 1, p_.b_init);
    S_ = p_.extended ? MatrixXd(p_.s_init * MatrixXd::Identity(n, n)) : MatrixXd::Zero(n, n);
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd& x, const VectorXd& y, VectorXd& xhat) const override {
    xhat.noalias() = A_ * y;
    xhat += b_.col(0);
    if (p_.extended) xhat.noalias() += S_ * x;
  }
  void Linearise(const VectorXd&, const VectorXd&) override {}
  const MatrixXd& My() const override { return A_; }
  const MatrixXd* Mx() const override { return p_.extended ? &S_ : nullptr; }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override { Map(x, y, xhat); }
  void Learn(const VectorXd& x_prev, const VectorXd& y_prev, const VectorXd&, const VectorXd& xi) override {
    if (p_.eps_a == 0.0) return;
    const double ea = p_.eps_a, clip = p_.clip, a_init = p_.a_init;  // locals: the updates cannot alias them
    for (Eigen::Index j = 0; j < A_.cols(); ++j)
      for (Eigen::Index i = 0; i < A_.rows(); ++i) A_(i, j) += Clip(ea * xi(i) * y_prev(j), clip);
    if (p_.damping > 0.0) {
      // model damping (docs/equations.md "Damping"): A drifts back towards A₀ = a_init·I with the cube of the
      // deviation, clipped on its own; S and b decay inside their own (clipped) updates
      const double d = p_.damping;
      for (Eigen::Index j = 0; j < A_.cols(); ++j)
        for (Eigen::Index i = 0; i < A_.rows(); ++i) {
          const double dev = (i == j ? a_init : 0.0) - A_(i, j);
          A_(i, j) += Clip(d * dev * dev * dev, clip);
        }
      for (Eigen::Index i = 0; i < b_.rows(); ++i) b_(i, 0) += Clip(ea * xi(i) - d * b_(i, 0), clip);
      if (p_.extended)
        for (Eigen::Index j = 0; j < S_.cols(); ++j)
          for (Eigen::Index i = 0; i < S_.rows(); ++i)
            S_(i, j) += Clip(ea * xi(i) * x_prev(j) - 10.0 * d * S_(i, j), clip);
      return;
    }
    for (Eigen::Index i = 0; i < b_.rows(); ++i) b_(i, 0) += Clip(ea * xi(i), clip);
    if (p_.extended)
      for (Eigen::Index j = 0; j < S_.cols(); ++j)
        for (Eigen::Index i = 0; i < S_.rows(); ++i) S_(i, j) += Clip(ea * xi(i) * x_prev(j), clip);
  }
  std::vector<NamedMatrix> Parameters() const override {
    std::vector<NamedMatrix> out{{"model/A", &A_}, {"model/b", &b_}};
    if (p_.extended) out.push_back({"model/S", &S_});
    return out;
  }
  bool Finite() const override { return A_.allFinite() && b_.allFinite() && S_.allFinite(); }
  void VisitState(StateArchive& a) override {
    a.Tag(p_.extended ? "linear_model/extended" : "linear_model");
    a(A_);
    a(b_);
    a(S_);
  }

 private:
  LinearModelParams p_;
  int n_, m_;
  MatrixXd A_, b_, S_;
};

// RLS on θ = [A b] with φ = [y; 1]: k = Pφ/(λ + φᵀPφ), θ ← θ + ξ kᵀ (a-priori ξ),
// P ← (P − k φᵀ P)/λ, P₀ = I/δ (docs/equations.md "RLS").
class RlsModel final : public ForwardModel {
 public:
  RlsModel(const RlsModelParams& p, int n, int m) : p_(p), n_(n), m_(m) {
    CheckShape(n, m, "rls model");
    if (!(p_.forgetting > 0.0 && p_.forgetting <= 1.0))
      throw std::invalid_argument("rls model: forgetting must be in (0, 1]");
    if (!(p_.delta > 0.0)) throw std::invalid_argument("rls model: delta must be > 0");
    A_ = p_.a_init * MatrixXd::Identity(n, m);
    b_ = MatrixXd::Zero(n, 1);
    P_ = MatrixXd::Identity(m + 1, m + 1) / p_.delta;
    phi_ = VectorXd::Zero(m + 1);
    k_ = VectorXd::Zero(m + 1);
    pphi_ = VectorXd::Zero(m + 1);
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd&, const VectorXd& y, VectorXd& xhat) const override {
    xhat.noalias() = A_ * y;
    xhat += b_.col(0);
  }
  void Linearise(const VectorXd&, const VectorXd&) override {}
  const MatrixXd& My() const override { return A_; }
  const MatrixXd* Mx() const override { return nullptr; }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override { Map(x, y, xhat); }
  void Learn(const VectorXd&, const VectorXd& y_prev, const VectorXd&, const VectorXd& xi) override {
    phi_.head(m_) = y_prev;
    phi_(m_) = 1.0;
    pphi_.noalias() = P_ * phi_;
    const double denom = p_.forgetting + phi_.dot(pphi_);
    k_ = pphi_ / denom;
    if (p_.eps_a == 1.0) {
      A_.noalias() += xi * k_.head(m_).transpose();
      b_.col(0) += xi * k_(m_);
    } else {  // the thesis program's scaled step; P's update below is the plain one
      A_.noalias() += p_.eps_a * xi * k_.head(m_).transpose();
      b_.col(0) += (p_.eps_a * k_(m_)) * xi;
    }
    // P ← (P − k (Pφ)ᵀ)/λ, using the symmetry of P (φᵀP = (Pφ)ᵀ); symmetrised against drift.
    P_.noalias() -= k_ * pphi_.transpose();
    P_ /= p_.forgetting;
    P_ = 0.5 * (P_ + P_.transpose()).eval();
  }
  std::vector<NamedMatrix> Parameters() const override {
    return {{"model/A", &A_}, {"model/b", &b_}, {"model/P", &P_}};
  }
  bool Finite() const override { return A_.allFinite() && b_.allFinite() && P_.allFinite(); }
  void VisitState(StateArchive& a) override {
    a.Tag("rls_model");
    a(A_);
    a(b_);
    a(P_);
    a(phi_);  // phi_, k_, pphi_: rewritten in every Learn before they are read; visited anyway
    a(k_);
    a(pphi_);
  }

 private:
  RlsModelParams p_;
  int n_, m_;
  MatrixXd A_, b_, P_;
  VectorXd phi_, k_, pphi_;
};

// Locally weighted regression, kernel = "motor" (see LwrModelParams): today's implementation before the
// one-pass LwrModel below, kept unchanged as the reference for tests and benchmarks (MakeLwrReferenceModel).
// With M = Σ w φφᵀ + λI, θ = M⁻¹(Σ w φ xᵀ + λθ₀)
// and residuals e_k = x_k − θᵀφ_k, the exact derivative of x̂ = θᵀφ_q with respect to y_q is
//   M_y = A + Σ_k e_k (φ_kᵀ M⁻¹ φ_q) (∂w_k/∂y_q)ᵀ,   ∂w_k/∂y_q = −w_k (y_q − y_k)/σ².
class LwrReferenceModel final : public ForwardModel {
 public:
  LwrReferenceModel(const LwrModelParams& p, int n, int m) : p_(p), n_(n), m_(m) {
    CheckShape(n, m, "lwr model");
    if (p_.window < 1) throw std::invalid_argument("lwr model: window must be >= 1");
    if (!(p_.sigma > 0.0)) throw std::invalid_argument("lwr model: sigma must be > 0");
    if (!(p_.ridge > 0.0)) throw std::invalid_argument("lwr model: ridge must be > 0");
    Y_ = MatrixXd::Zero(m + 1, p_.window);
    X_ = MatrixXd::Zero(n, p_.window);
    prior_ = MatrixXd::Zero(m + 1, n);
    prior_.topRows(m) = p_.a_init * MatrixXd::Identity(m, n);
    A_ = MatrixXd::Zero(n, m);
    b_ = MatrixXd::Zero(n, 1);
    My_ = MatrixXd::Zero(n, m);
    y_lin_ = VectorXd::Zero(m);
    Fit(VectorXd::Zero(m), theta_, My_);
    A_ = theta_.topRows(m).transpose();
    b_.col(0) = theta_.row(m).transpose();
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd&, const VectorXd& y, VectorXd& xhat) const override {
    MatrixXd theta, my;
    Fit(y, theta, my);
    VectorXd phi(m_ + 1);
    phi << y, 1.0;
    xhat = theta.transpose() * phi;
  }
  void Linearise(const VectorXd&, const VectorXd& y) override {
    y_lin_ = y;
    Fit(y, theta_, My_);
    A_ = theta_.topRows(m_).transpose();
    b_.col(0) = theta_.row(m_).transpose();
  }
  const MatrixXd& My() const override { return My_; }
  const MatrixXd* Mx() const override { return nullptr; }
  bool Curved() const override { return true; }
  void Curvature(const VectorXd& chi, const VectorXd&, const VectorXd& w, VectorXd& tau) const override {
    const double d = 1e-4 * p_.sigma;
    MatrixXd theta, mp, mm;
    VectorXd yp = y_lin_, ym = y_lin_;
    for (int k = 0; k < m_; ++k) {
      yp[k] += d;
      ym[k] -= d;
      Fit(yp, theta, mp);
      Fit(ym, theta, mm);
      tau[k] = chi.dot((mp - mm) * w) / (2 * d);
      yp[k] = ym[k] = y_lin_[k];
    }
  }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override {
    Linearise(x, y);
    xhat = A_ * y + b_.col(0);
  }
  void Learn(const VectorXd&, const VectorXd& y_prev, const VectorXd& x, const VectorXd&) override {
    Y_.col(next_).head(m_) = y_prev;
    Y_(m_, next_) = 1.0;
    X_.col(next_) = x;
    next_ = (next_ + 1) % p_.window;
    count_ = std::min(count_ + 1, p_.window);
  }
  std::vector<NamedMatrix> Parameters() const override { return {{"model/A", &A_}, {"model/b", &b_}}; }
  bool Finite() const override { return A_.allFinite() && b_.allFinite() && My_.allFinite(); }
  void VisitState(StateArchive& a) override {
    // Not visited: prior_ (configuration).
    a.Tag("lwr_reference_model");
    a(Y_);
    a(X_);
    a(next_);
    a(count_);
    CheckRing(a, next_, count_, p_.window, "lwr reference model");
    a(theta_);
    a(A_);
    a(b_);
    a(My_);
    a(y_lin_);
  }

 private:
  // The weighted ridge fit at query y: θ ((m+1)×n) and the exact M_y (n×m).
  void Fit(const VectorXd& y, MatrixXd& theta, MatrixXd& my) const {
    const int c = count_, q = m_ + 1;
    const auto Y = Y_.leftCols(c);
    const auto X = X_.leftCols(c);
    VectorXd w(c);
    for (int k = 0; k < c; ++k) w[k] = std::exp(-(Y.col(k).head(m_) - y).squaredNorm() / (2 * p_.sigma * p_.sigma));
    MatrixXd M = Y * w.asDiagonal() * Y.transpose();
    M.diagonal().array() += p_.ridge;
    MatrixXd rhs = Y * w.asDiagonal() * X.transpose();
    rhs += p_.ridge * prior_;
    Eigen::LDLT<MatrixXd> ldlt(M);
    theta = ldlt.solve(rhs);
    my = theta.topRows(m_).transpose();
    if (c == 0) return;
    VectorXd phi(q);
    phi << y, 1.0;
    const VectorXd v = ldlt.solve(phi);
    const MatrixXd E = X - theta.transpose() * Y;                                    // n×c residuals
    const VectorXd s = (Y.transpose() * v).cwiseProduct(w) / (p_.sigma * p_.sigma);  // c
    // Σ_k e_k s_k (y_k − y)ᵀ
    const MatrixXd D = Y.topRows(m_).colwise() - y;  // m×c
    my.noalias() += E * s.asDiagonal() * D.transpose();
  }

  LwrModelParams p_;
  int n_, m_;
  MatrixXd Y_, X_, prior_;  // samples: φ_k = [y_k; 1] and x_k, ring buffer
  int next_ = 0, count_ = 0;
  MatrixXd theta_, A_, b_, My_;
  VectorXd y_lin_;
};

// The sweeps over the stored samples of the one-pass LWR model below: for runtime sizes in plain loops,
// and for compile-time sizes N = n, M = m ≤ 4 with Eigen's fixed-size types (unrolled, the accumulators
// in registers). Samples are columns: φ_k = Y[k·q .. k·q+q) with Y[k·q+m] = 1, x_k = X[k·n .. k·n+n).
struct LwrSweep {
  int c, n, m;
  const double* Y;
  const double* X;
  const double* yq;  // the query y (m)
  double inv_s2;     // 1/σ²
};

// The weights w_k = exp(−‖y_k − y‖²/(2σ²)) into w, in a loop of their own (the exponentials overlap).
void LwrWeights(const LwrSweep& s, double* __restrict w) {
  const int m = s.m, q = m + 1;
  const double half = 0.5 * s.inv_s2;
  for (int k = 0; k < s.c; ++k) {
    const double* yk = s.Y + static_cast<std::ptrdiff_t>(k) * q;
    double r2 = 0.0;
    for (int i = 0; i < m; ++i) {
      const double d = yk[i] - s.yq[i];
      r2 += d * d;
    }
    w[k] = std::exp(-r2 * half);
  }
}

// Sweep 1: the weights into w; M = Σ w φφᵀ (q×q, both triangles) and R = Σ w φxᵀ (q×n).
void LwrFitSweep(const LwrSweep& s, double* __restrict w, double* __restrict Ma, double* __restrict Ra) {
  const int n = s.n, q = s.m + 1;
  for (int i = 0; i < q * q; ++i) Ma[i] = 0.0;
  for (int i = 0; i < q * n; ++i) Ra[i] = 0.0;
  LwrWeights(s, w);
  for (int k = 0; k < s.c; ++k) {
    const double* yk = s.Y + static_cast<std::ptrdiff_t>(k) * q;
    const double* xk = s.X + static_cast<std::ptrdiff_t>(k) * n;
    const double wk = w[k];
    for (int j = 0; j < q; ++j) {  // lower triangle of M, column j
      const double a = wk * yk[j];
      for (int i = j; i < q; ++i) Ma[j * q + i] += a * yk[i];
    }
    for (int j = 0; j < n; ++j) {  // R, column j
      const double a = wk * xk[j];
      for (int i = 0; i < q; ++i) Ra[j * q + i] += a * yk[i];
    }
  }
  for (int j = 0; j < q; ++j)
    for (int i = j + 1; i < q; ++i) Ma[i * q + j] = Ma[j * q + i];
}

// Sweep 2, given v = M⁻¹φ_q and θᵀ (n×q): p_k = φ_kᵀv, e_k = x_k − θᵀφ_k (into E, n per sample) and, if
// My is given (n×m, holding A), M_y += Σ_k (w_k p_k/σ²) e_k (y_k − y)ᵀ.
void LwrResidualSweep(const LwrSweep& s, const double* __restrict w, const double* __restrict v,
                      const double* __restrict thetaT, double* __restrict p, double* __restrict E,
                      double* __restrict My) {
  const int n = s.n, m = s.m, q = m + 1;
  for (int k = 0; k < s.c; ++k) {
    const double* yk = s.Y + static_cast<std::ptrdiff_t>(k) * q;
    const double* xk = s.X + static_cast<std::ptrdiff_t>(k) * n;
    double* ek = E + static_cast<std::ptrdiff_t>(k) * n;
    double pk = 0.0;
    for (int i = 0; i < q; ++i) pk += yk[i] * v[i];
    p[k] = pk;
    for (int j = 0; j < n; ++j) ek[j] = xk[j];
    for (int i = 0; i < q; ++i) {  // e_k −= θᵀφ_k
      const double a = yk[i];
      for (int j = 0; j < n; ++j) ek[j] -= a * thetaT[i * n + j];
    }
    if (My != nullptr) {
      const double cw = w[k] * pk * s.inv_s2;
      for (int i = 0; i < m; ++i) {
        const double a = cw * (yk[i] - s.yq[i]);
        for (int j = 0; j < n; ++j) My[i * n + j] += a * ek[j];
      }
    }
  }
}

// Curvature sweep A, for χ and u: ε_k = χᵀe_k (into eps), s_k = (y_k − y)ᵀu; ρ = Σ (w ε s/σ²) φ_k and
// h = Σ (w s p/σ²) φ_k (q each), t = Σ (w s p ε/σ⁴)(y_k − y) (m), t0 = Σ w p ε (returned).
double LwrCurvatureSweepA(const LwrSweep& s, const double* __restrict w, const double* __restrict p,
                          const double* __restrict E, const double* __restrict chi, const double* __restrict u,
                          double* __restrict eps, double* __restrict rho, double* __restrict h, double* __restrict t) {
  const int n = s.n, m = s.m, q = m + 1;
  for (int i = 0; i < q; ++i) rho[i] = h[i] = 0.0;
  for (int i = 0; i < m; ++i) t[i] = 0.0;
  double t0 = 0.0;
  const double is2 = s.inv_s2;
  for (int k = 0; k < s.c; ++k) {
    const double* yk = s.Y + static_cast<std::ptrdiff_t>(k) * q;
    const double* ek = E + static_cast<std::ptrdiff_t>(k) * n;
    double e = 0.0;
    for (int j = 0; j < n; ++j) e += ek[j] * chi[j];
    double sk = 0.0;
    for (int i = 0; i < m; ++i) sk += (yk[i] - s.yq[i]) * u[i];
    eps[k] = e;
    const double wk = w[k], pk = p[k];
    const double a = wk * e * sk * is2, g = wk * sk * pk * is2, tk = g * e * is2;
    for (int i = 0; i < q; ++i) {
      rho[i] += a * yk[i];
      h[i] += g * yk[i];
    }
    for (int i = 0; i < m; ++i) t[i] += tk * (yk[i] - s.yq[i]);
    t0 += wk * pk * e;
  }
  return t0;
}

// Curvature sweep B, given ξ and β_u (q each): τ += Σ_k (w_k/σ²)(ε_k φ_kᵀξ − p_k φ_kᵀβ_u)(y_k − y).
void LwrCurvatureSweepB(const LwrSweep& s, const double* __restrict w, const double* __restrict p,
                        const double* __restrict eps, const double* __restrict xi, const double* __restrict bu,
                        double* __restrict tau) {
  const int m = s.m, q = m + 1;
  for (int k = 0; k < s.c; ++k) {
    const double* yk = s.Y + static_cast<std::ptrdiff_t>(k) * q;
    double px = 0.0, pb = 0.0;
    for (int i = 0; i < q; ++i) {
      px += yk[i] * xi[i];
      pb += yk[i] * bu[i];
    }
    const double g = w[k] * s.inv_s2 * (eps[k] * px - p[k] * pb);
    for (int i = 0; i < m; ++i) tau[i] += g * (yk[i] - s.yq[i]);
  }
}

// The same four sweeps for compile-time n = N, m = M.
template <int N, int M>
struct LwrFixedSweeps {
  static constexpr int Q = M + 1;
  using VecQ = Eigen::Matrix<double, Q, 1>;
  using VecM = Eigen::Matrix<double, M, 1>;
  using VecN = Eigen::Matrix<double, N, 1>;
  using CVecQ = Eigen::Map<const VecQ>;
  using CVecN = Eigen::Map<const VecN>;

  static void Fit(const LwrSweep& s, double* __restrict w, double* __restrict Mout, double* __restrict Rout) {
    LwrWeights(s, w);
    Eigen::Matrix<double, Q, Q> Ma = Eigen::Matrix<double, Q, Q>::Zero();
    Eigen::Matrix<double, Q, N> Ra = Eigen::Matrix<double, Q, N>::Zero();
    for (int k = 0; k < s.c; ++k) {
      const CVecQ phi(s.Y + static_cast<std::ptrdiff_t>(k) * Q);
      const CVecN x(s.X + static_cast<std::ptrdiff_t>(k) * N);
      const VecQ wp = w[k] * phi;
      Ma.noalias() += wp * phi.transpose();
      Ra.noalias() += wp * x.transpose();
    }
    Ma.template triangularView<Eigen::StrictlyUpper>() = Ma.transpose();  // the lower triangle, mirrored
    Eigen::Map<Eigen::Matrix<double, Q, Q>> mo(Mout);
    Eigen::Map<Eigen::Matrix<double, Q, N>> ro(Rout);
    mo = Ma;
    ro = Ra;
  }

  static void Residual(const LwrSweep& s, const double* __restrict w, const double* __restrict vp,
                       const double* __restrict thetaT, double* __restrict p, double* __restrict E,
                       double* __restrict My) {
    const VecQ v = CVecQ(vp);
    const Eigen::Matrix<double, N, Q> tT = Eigen::Map<const Eigen::Matrix<double, N, Q>>(thetaT);
    const VecM yq = Eigen::Map<const VecM>(s.yq);
    Eigen::Matrix<double, N, M> Mya = Eigen::Matrix<double, N, M>::Zero();
    for (int k = 0; k < s.c; ++k) {
      const CVecQ phi(s.Y + static_cast<std::ptrdiff_t>(k) * Q);
      const CVecN x(s.X + static_cast<std::ptrdiff_t>(k) * N);
      const double pk = phi.dot(v);
      p[k] = pk;
      const VecN e = x - tT * phi;
      Eigen::Map<VecN> ek(E + static_cast<std::ptrdiff_t>(k) * N);
      ek = e;
      if (My != nullptr) Mya.noalias() += (w[k] * pk * s.inv_s2 * e) * (phi.template head<M>() - yq).transpose();
    }
    if (My != nullptr) {
      Eigen::Map<Eigen::Matrix<double, N, M>> my(My);
      my += Mya;
    }
  }

  static double CurvatureA(const LwrSweep& s, const double* __restrict w, const double* __restrict p,
                           const double* __restrict E, const double* __restrict chip, const double* __restrict up,
                           double* __restrict eps, double* __restrict rho, double* __restrict h, double* __restrict t) {
    const VecN chi = CVecN(chip);
    const VecM u = Eigen::Map<const VecM>(up), yq = Eigen::Map<const VecM>(s.yq);
    VecQ ra = VecQ::Zero(), ha = VecQ::Zero();
    VecM ta = VecM::Zero();
    double t0 = 0.0;
    const double is2 = s.inv_s2;
    for (int k = 0; k < s.c; ++k) {
      const CVecQ phi(s.Y + static_cast<std::ptrdiff_t>(k) * Q);
      const double e = CVecN(E + static_cast<std::ptrdiff_t>(k) * N).dot(chi);
      const VecM d = phi.template head<M>() - yq;
      const double sk = d.dot(u);
      eps[k] = e;
      const double wk = w[k], pk = p[k];
      const double a = wk * e * sk * is2, g = wk * sk * pk * is2;
      ra += a * phi;
      ha += g * phi;
      ta += (g * e * is2) * d;
      t0 += wk * pk * e;
    }
    Eigen::Map<VecQ> rho_out(rho), h_out(h);
    Eigen::Map<VecM> t_out(t);
    rho_out = ra;
    h_out = ha;
    t_out = ta;
    return t0;
  }

  static void CurvatureB(const LwrSweep& s, const double* __restrict w, const double* __restrict p,
                         const double* __restrict eps, const double* __restrict xip, const double* __restrict bup,
                         double* __restrict tau) {
    const VecQ xi = CVecQ(xip), bu = CVecQ(bup);
    const VecM yq = Eigen::Map<const VecM>(s.yq);
    VecM ta = Eigen::Map<const VecM>(tau);
    for (int k = 0; k < s.c; ++k) {
      const CVecQ phi(s.Y + static_cast<std::ptrdiff_t>(k) * Q);
      const double g = w[k] * s.inv_s2 * (eps[k] * phi.dot(xi) - p[k] * phi.dot(bu));
      ta += g * (phi.template head<M>() - yq);
    }
    Eigen::Map<VecM> tau_out(tau);
    tau_out = ta;
  }
};

struct LwrKernels {
  void (*fit)(const LwrSweep&, double*, double*, double*);
  void (*residual)(const LwrSweep&, const double*, const double*, const double*, double*, double*, double*);
  double (*curvature_a)(const LwrSweep&, const double*, const double*, const double*, const double*, const double*,
                        double*, double*, double*, double*);
  void (*curvature_b)(const LwrSweep&, const double*, const double*, const double*, const double*, const double*,
                      double*);
};

template <int N, int M>
LwrKernels LwrKernelsFor() {
  using F = LwrFixedSweeps<N, M>;
  return {&F::Fit, &F::Residual, &F::CurvatureA, &F::CurvatureB};
}

LwrKernels LwrKernelsDynamic() { return {&LwrFitSweep, &LwrResidualSweep, &LwrCurvatureSweepA, &LwrCurvatureSweepB}; }

template <int N>
LwrKernels LwrKernelsForM(int m) {
  switch (m) {
    case 1:
      return LwrKernelsFor<N, 1>();
    case 2:
      return LwrKernelsFor<N, 2>();
    case 3:
      return LwrKernelsFor<N, 3>();
    case 4:
      return LwrKernelsFor<N, 4>();
    default:
      return LwrKernelsDynamic();
  }
}

// Compile-time sizes for n, m ≤ 4, runtime sizes otherwise.
LwrKernels ChooseLwrKernels(int n, int m) {
  switch (n) {
    case 1:
      return LwrKernelsForM<1>(m);
    case 2:
      return LwrKernelsForM<2>(m);
    case 3:
      return LwrKernelsForM<3>(m);
    case 4:
      return LwrKernelsForM<4>(m);
    default:
      return LwrKernelsDynamic();
  }
}

// Locally weighted regression, kernel = "motor" (see LwrModelParams; docs/equations.md "LWR model"), the
// same model as LwrReferenceModel computed in one pass. Linearise (and Predict) at y_q make two sweeps over
// the c stored samples: the first forms the weights w_k, M = Σ w φφᵀ + λI and R = Σ w φxᵀ + λθ₀, then
// θ = M⁻¹R and v = M⁻¹φ_q from one LDLT factorisation; the second forms p_k = φ_kᵀv, the residuals
// e_k = x_k − θᵀφ_k and M_y = A + Σ_k (w_k p_k/σ²) e_k (y_k − y_q)ᵀ. The weights, p_k, e_k and the
// factorisation stay cached for Curvature, which is the exact Hessian-vector product of the scalar
// f(y) = χᵀx̂(y) in two further O(c·(n+q+m)) sweeps instead of 2m finite-difference fits. Learn invalidates
// the cache (Curvature then refits at the linearisation point). All workspaces are preallocated: no heap
// allocation per step. Map, being const, fits into its own local buffers.
class LwrModel final : public ForwardModel {
 public:
  LwrModel(const LwrModelParams& p, int n, int m) : p_(p), n_(n), m_(m), q_(m + 1) {
    CheckShape(n, m, "lwr model");
    if (p_.window < 1) throw std::invalid_argument("lwr model: window must be >= 1");
    if (!(p_.sigma > 0.0)) throw std::invalid_argument("lwr model: sigma must be > 0");
    if (!(p_.ridge > 0.0)) throw std::invalid_argument("lwr model: ridge must be > 0");
    kernels_ = ChooseLwrKernels(n, m);
    inv_s2_ = 1.0 / (p_.sigma * p_.sigma);
    Y_ = MatrixXd::Zero(q_, p_.window);
    X_ = MatrixXd::Zero(n, p_.window);
    A_ = MatrixXd::Zero(n, m);
    b_ = MatrixXd::Zero(n, 1);
    My_ = MatrixXd::Zero(n, m);
    y_lin_ = VectorXd::Zero(m);
    Fit& f = fit_;
    f.w = VectorXd::Zero(p_.window);
    f.p = VectorXd::Zero(p_.window);
    f.E = MatrixXd::Zero(n, p_.window);
    f.M = MatrixXd::Zero(q_, q_);
    f.R = MatrixXd::Zero(q_, n);
    f.theta = MatrixXd::Zero(q_, n);
    f.thetaT = MatrixXd::Zero(n, q_);
    f.phi = VectorXd::Zero(q_);
    f.v = VectorXd::Zero(q_);
    f.ldlt.compute(
        MatrixXd::Identity(q_, q_));  // sizes it and sets its state: a moved, never-computed LDLT reads an unset m_info
    eps_ = VectorXd::Zero(p_.window);
    rho_ = VectorXd::Zero(q_);
    hv_ = VectorXd::Zero(q_);
    bu_ = VectorXd::Zero(q_);
    xi_ = VectorXd::Zero(q_);
    t3_ = VectorXd::Zero(m);
    Linearise(VectorXd::Zero(n), y_lin_);
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd&, const VectorXd& y, VectorXd& xhat) const override {
    MatrixXd M(q_, q_), R(q_, n_);
    VectorXd w(std::max(count_, 1));
    kernels_.fit(Sweep(y), w.data(), M.data(), R.data());
    AddPrior(M, R);
    Eigen::LDLT<MatrixXd> ldlt(M);
    const MatrixXd theta = ldlt.solve(R);
    VectorXd phi(q_);
    phi << y, 1.0;
    xhat = theta.transpose() * phi;
  }
  void Linearise(const VectorXd&, const VectorXd& y) override {
    y_lin_ = y;
    Refit(&My_);
    A_ = fit_.thetaT.leftCols(m_);
    b_.col(0) = fit_.thetaT.col(m_);
  }
  const MatrixXd& My() const override { return My_; }
  const MatrixXd* Mx() const override { return nullptr; }
  bool Curved() const override { return true; }
  // τ = H_f u for f(y) = χᵀx̂(y) (docs/equations.md "LWR model"); `eta` is unused (no M_x).
  void Curvature(const VectorXd& chi, const VectorXd&, const VectorXd& u, VectorXd& tau) const override {
    if (!fit_.valid) Refit(nullptr);
    const Fit& f = fit_;
    if (tau.size() != m_) tau.resize(m_);
    const LwrSweep s = Sweep(y_lin_);
    const double t0 = kernels_.curvature_a(s, f.w.data(), f.p.data(), f.E.data(), chi.data(), u.data(), eps_.data(),
                                           rho_.data(), hv_.data(), t3_.data());
    // β_u = M⁻¹ρ, ξ = M⁻¹([u; 0] − h)
    bu_ = f.ldlt.solve(rho_);
    hv_.head(m_) -= u;
    hv_ = -hv_;
    xi_ = f.ldlt.solve(hv_);
    for (int i = 0; i < m_; ++i) tau[i] = t3_[i] + bu_[i] - u[i] * t0 * inv_s2_;
    kernels_.curvature_b(s, f.w.data(), f.p.data(), eps_.data(), xi_.data(), bu_.data(), tau.data());
  }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override {
    Linearise(x, y);
    xhat.noalias() = A_ * y;
    xhat += b_.col(0);
  }
  void Learn(const VectorXd&, const VectorXd& y_prev, const VectorXd& x, const VectorXd&) override {
    Y_.col(next_).head(m_) = y_prev;
    Y_(m_, next_) = 1.0;
    X_.col(next_) = x;
    next_ = (next_ + 1) % p_.window;
    count_ = std::min(count_ + 1, p_.window);
    fit_.valid = false;
  }
  std::vector<NamedMatrix> Parameters() const override { return {{"model/A", &A_}, {"model/b", &b_}}; }
  bool Finite() const override { return A_.allFinite() && b_.allFinite() && My_.allFinite(); }
  void VisitState(StateArchive& a) override {
    // Not visited: kernels_, inv_s2_ (configuration) and the Curvature workspaces (written before they
    // are read). The samples fill a ring of `window` columns, of which count_ are in use: the ring has
    // the window's fixed size, the count says how much of it is data. The fit cache is not stored: it
    // is a function of the samples and y_lin_ (Learn invalidates it), so a loaded model with a valid
    // cache refits it, which gives the same bits.
    a.Tag("lwr_model");
    a(Y_);
    a(X_);
    a(next_);
    a(count_);
    CheckRing(a, next_, count_, p_.window, "lwr model");
    a(A_);
    a(b_);
    a(My_);
    a(y_lin_);
    a(fit_.valid);
    if (a.loading() && fit_.valid) Refit(nullptr);
  }

 private:
  // The fit at the linearisation point, cached for Curvature.
  struct Fit {
    VectorXd w, p;    // per sample: w_k, p_k = φ_kᵀ M⁻¹ φ_q
    MatrixXd E;       // n×window: e_k = x_k − θᵀφ_k
    MatrixXd M, R;    // q×q, q×n
    MatrixXd theta;   // q×n, θ = M⁻¹R
    MatrixXd thetaT;  // n×q, θᵀ = [A b]
    VectorXd phi, v;  // q: φ_q, M⁻¹φ_q
    Eigen::LDLT<MatrixXd> ldlt;
    bool valid = false;
  };

  LwrSweep Sweep(const VectorXd& y) const { return {count_, n_, m_, Y_.data(), X_.data(), y.data(), inv_s2_}; }

  // M += λI, R += λθ₀ with θ₀ = [a_init·I 0]ᵀ.
  void AddPrior(MatrixXd& M, MatrixXd& R) const {
    M.diagonal().array() += p_.ridge;
    for (int i = 0; i < std::min(m_, n_); ++i) R(i, i) += p_.ridge * p_.a_init;
  }

  // Fits at y_lin_ into fit_ (and M_y into *my if given).
  void Refit(MatrixXd* my) const {
    Fit& f = fit_;
    const LwrSweep s = Sweep(y_lin_);
    kernels_.fit(s, f.w.data(), f.M.data(), f.R.data());
    AddPrior(f.M, f.R);
    f.ldlt.compute(f.M);
    f.theta = f.ldlt.solve(f.R);
    f.thetaT = f.theta.transpose();
    f.phi.head(m_) = y_lin_;
    f.phi[m_] = 1.0;
    f.v = f.ldlt.solve(f.phi);
    if (my != nullptr) *my = f.thetaT.leftCols(m_);
    kernels_.residual(s, f.w.data(), f.v.data(), f.thetaT.data(), f.p.data(), f.E.data(),
                      my != nullptr ? my->data() : nullptr);
    f.valid = true;
  }

  LwrModelParams p_;
  int n_, m_, q_;
  LwrKernels kernels_{};
  double inv_s2_ = 1.0;
  MatrixXd Y_, X_;  // samples: φ_k = [y_k; 1] and x_k, ring buffer
  int next_ = 0, count_ = 0;
  MatrixXd A_, b_, My_;
  VectorXd y_lin_;
  mutable Fit fit_;
  // Curvature workspaces
  mutable VectorXd eps_, rho_, hv_, bu_, xi_, t3_;
};

// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations, in place and without heap
// allocation: on entry a is symmetric; on return its diagonal holds the eigenvalues and a_in = v·diag·vᵀ
// with v orthogonal (its columns the eigenvectors), to round-off. An off-diagonal element is rotated
// away unless it is negligible next to its diagonal pair (|a_pq| ≤ ε·√|a_pp|·√|a_qq|, the criterion that
// keeps small eigenvalues relatively accurate) or to the matrix (≤ ε²·max|a|); sweeps stop when none is left.
void SymmetricEigenInPlace(MatrixXd& a, MatrixXd& v) {
  const Eigen::Index m = a.rows();
  const double eps = std::numeric_limits<double>::epsilon();
  v.setIdentity();
  const double floor = eps * eps * (m > 0 ? a.cwiseAbs().maxCoeff() : 0.0);
  for (int sweep = 0; sweep < 64; ++sweep) {
    bool rotated = false;
    for (Eigen::Index q = 1; q < m; ++q) {
      for (Eigen::Index p = 0; p < q; ++p) {
        const double apq = a(p, q);
        if (std::abs(apq) <= floor ||
            std::abs(apq) <= eps * std::sqrt(std::abs(a(p, p))) * std::sqrt(std::abs(a(q, q))))
          continue;
        rotated = true;
        // rotation J (J_pp = J_qq = c, J_pq = s, J_qp = −s) with (JᵀaJ)_pq = 0
        const double theta = (a(q, q) - a(p, p)) / (2.0 * apq);
        const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::abs(theta) + std::hypot(theta, 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (Eigen::Index k = 0; k < m; ++k) {  // a ← a J
          const double akp = a(k, p), akq = a(k, q);
          a(k, p) = c * akp - s * akq;
          a(k, q) = s * akp + c * akq;
        }
        for (Eigen::Index k = 0; k < m; ++k) {  // a ← Jᵀ a
          const double apk = a(p, k), aqk = a(q, k);
          a(p, k) = c * apk - s * aqk;
          a(q, k) = s * apk + c * aqk;
        }
        a(p, q) = a(q, p) = 0.0;
        for (Eigen::Index k = 0; k < m; ++k) {  // v ← v J
          const double vkp = v(k, p), vkq = v(k, q);
          v(k, p) = c * vkp - s * vkq;
          v(k, q) = s * vkp + c * vkq;
        }
      }
    }
    if (!rotated) return;
  }
}

// LWR in the thesis author's Ch. 4 program's form (LwrModelParams, kernel = "sensor"; docs/equations.md
// "LWR model"). At a query x: w_k = exp(−‖x − x_k‖/(2σ²)), G = Σ w_k y_k y_kᵀ = YᵀWY, R = Σ w_k y_k x_kᵀ = YᵀWX,
// Aᵀ = G⁺R + a_init·(I − G⁺G)·I_{m×n}: the pseudo-inverse fit where the weighted samples span motor space,
// the prior a_init·I in the directions they do not (all of them while the buffer is empty). G⁺ comes from
// G = V Λ Vᵀ with eigenvalues ≤ m·ε·λ_max counted as zero. No per-step heap allocation.
class LwrSensorModel final : public ForwardModel {
 public:
  LwrSensorModel(const LwrModelParams& p, int n, int m) : p_(p), n_(n), m_(m) {
    CheckShape(n, m, "lwr model");
    if (p_.window < 1) throw std::invalid_argument("lwr model: window must be >= 1");
    if (!(p_.sigma_sq > 0.0)) throw std::invalid_argument("lwr model: sigma_sq must be > 0");
    X_ = MatrixXd::Zero(n, p_.window);
    Y_ = MatrixXd::Zero(m, p_.window);
    work_ = Work(n, m, p_.window);
    A_ = p_.a_init * MatrixXd::Identity(n, m);
    S_ = p_.s_fixed * MatrixXd::Identity(n, n);
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd& x, const VectorXd& y, VectorXd& xhat) const override {
    Work work(n_, m_, p_.window);
    MatrixXd a(n_, m_);
    Fit(x, work, a);
    xhat = a * y;
  }
  void Linearise(const VectorXd& x, const VectorXd&) override { Fit(x, work_, A_); }
  const MatrixXd& My() const override { return A_; }
  const MatrixXd* Mx() const override { return p_.s_fixed != 0.0 ? &S_ : nullptr; }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override {
    Fit(x, work_, A_);
    xhat.noalias() = A_ * y;  // the program's prediction: no S x, even when M_x = S
  }
  void Learn(const VectorXd& x_prev, const VectorXd& y_prev, const VectorXd& x, const VectorXd&) override {
    // forward pair: the motor y_{t−1} with the sensors x_t that followed it; same-step pair: y_{t−1} with
    // x_{t−1}, the sensors it was computed from
    X_.col(next_) = p_.same_step_pairs ? x_prev : x;
    Y_.col(next_) = y_prev;
    next_ = (next_ + 1) % p_.window;
    count_ = std::min(count_ + 1, p_.window);
  }
  std::vector<NamedMatrix> Parameters() const override { return {{"model/A", &A_}}; }
  bool Finite() const override { return A_.allFinite(); }
  void VisitState(StateArchive& a) override {
    // Not visited: work_ (the fit's buffers, written before they are read). S_ is fixed; visited anyway.
    a.Tag("lwr_sensor_model");
    a(X_);
    a(Y_);
    a(next_);
    a(count_);
    CheckRing(a, next_, count_, p_.window, "lwr model");
    a(A_);
    a(S_);
  }

 private:
  struct Work {
    Work() = default;
    Work(int n, int m, int window)
        : WY(MatrixXd::Zero(m, window)),
          G(MatrixXd::Zero(m, m)),
          V(MatrixXd::Zero(m, m)),
          R(MatrixXd::Zero(m, n)),
          T(MatrixXd::Zero(m, n)) {}
    MatrixXd WY, G, V, R, T;
  };

  // The weighted fit at query x into a (n×m), using work's preallocated buffers.
  void Fit(const VectorXd& x, Work& k, MatrixXd& a) const {
    const int c = count_;
    const double inv = 1.0 / (2.0 * p_.sigma_sq);
    if (c == 0) {
      k.G.setZero();
      k.R.setZero();
    } else {
      for (int j = 0; j < c; ++j) k.WY.col(j) = std::exp(-(X_.col(j) - x).norm() * inv) * Y_.col(j);
      k.G.noalias() = k.WY.leftCols(c) * Y_.leftCols(c).transpose();  // YᵀWY, m×m
      k.R.noalias() = k.WY.leftCols(c) * X_.leftCols(c).transpose();  // YᵀWX, m×n
    }
    SymmetricEigenInPlace(k.G, k.V);  // G = V Λ Vᵀ, Λ on G's diagonal
    const double lmax = k.G.diagonal().maxCoeff();
    const double tol = m_ * std::numeric_limits<double>::epsilon() * lmax;
    k.T.noalias() = k.V.transpose() * k.R;  // in eigen-coordinates: Λ⁺ VᵀR, or the prior's Vᵀ a_init·I_{m×n}
    for (int i = 0; i < m_; ++i) {
      const double l = k.G(i, i);
      if (lmax > 0.0 && l > tol) {
        k.T.row(i) /= l;
      } else {
        for (int j = 0; j < n_; ++j) k.T(i, j) = j < m_ ? p_.a_init * k.V(j, i) : 0.0;
      }
    }
    a.noalias() = k.T.transpose() * k.V.transpose();  // A = (V T)ᵀ
  }

  LwrModelParams p_;
  int n_, m_;
  MatrixXd X_, Y_;  // samples x_k, y_k, ring buffer
  int next_ = 0, count_ = 0;
  Work work_;
  MatrixXd A_, S_;
};

// Echo-state network, thesis eqs 4.3-4.4 with docs/equations.md (trained: output weights). The one-step
// map from the reservoir state s_prev of the last prediction:
//   a = W^{xs} x + W^{ys} y + W^{ss} s_prev,  s = tanh(a),
//   x̂ = W^{xo} x + W^{yo} y + W^{so} s + b.
// Jacobians: M_y = W^{yo} + W^{so} D' W^{ys}, M_x = W^{xo} + W^{so} D' W^{xs}, D' = diag(1 − s²);
// curvature τ = W^{ysᵀ} ((W^{soᵀ} χ) ⊙ d'' ⊙ (W^{xs} η + W^{ys} w)), d'' = −2 s (1 − s²).
class EsnModel final : public ForwardModel {
 public:
  EsnModel(const EsnModelParams& p, int n, int m, Rng& rng) : p_(p), n_(n), m_(m) {
    CheckShape(n, m, "esn model");
    const int q = p_.units;
    if (q < 1) throw std::invalid_argument("esn model: units must be >= 1");
    Wxs_ = MatrixXd(q, n);
    Wys_ = MatrixXd(q, m);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < q; ++i) Wxs_(i, j) = rng.Uniform(-p_.input_scaling, p_.input_scaling);
    for (Eigen::Index j = 0; j < m; ++j)
      for (Eigen::Index i = 0; i < q; ++i) Wys_(i, j) = rng.Uniform(-p_.input_scaling, p_.input_scaling);
    Wss_ = MatrixXd::Zero(q, q);
    for (Eigen::Index j = 0; j < q; ++j)
      for (Eigen::Index i = 0; i < q; ++i)
        if (rng.Uniform(0.0, 1.0) < p_.connectivity) Wss_(i, j) = rng.Uniform(-1.0, 1.0);
    const double rho = SpectralRadius(Wss_);
    if (rho > 0.0) Wss_ *= p_.spectral_radius / rho;
    Wxo_ = p_.xo_init * MatrixXd::Identity(n, n);
    Wyo_ = p_.a_init * MatrixXd::Identity(n, m);
    Wso_ = MatrixXd::Zero(n, q);
    b_ = MatrixXd::Zero(n, 1);
    s_ = VectorXd::Zero(q);
    s_prev_ = VectorXd::Zero(q);
    a_ = VectorXd::Zero(q);
    sl_ = VectorXd::Zero(q);
    d1_ = VectorXd::Zero(q);
    d2_ = VectorXd::Zero(q);
    u_ = VectorXd::Zero(q);
    v_ = VectorXd::Zero(q);
    My_ = Wyo_;
    Mx_ = Wxo_;
    tmp_ = MatrixXd::Zero(n, q);
    if (p_.rls_readout) {
      if (!(p_.forgetting > 0.0 && p_.forgetting <= 1.0))
        throw std::invalid_argument("esn model: forgetting must be in (0, 1]");
      if (!(p_.delta > 0.0)) throw std::invalid_argument("esn model: delta must be > 0");
      const int f = n + m + q + 1;
      P_ = MatrixXd::Identity(f, f) / p_.delta;
      phi_ = VectorXd::Zero(f);
      pphi_ = VectorXd::Zero(f);
      k_ = VectorXd::Zero(f);
    }
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd& x, const VectorXd& y, VectorXd& xhat) const override {
    VectorXd s = (Wxs_ * x + Wys_ * y + Wss_ * s_prev_).array().tanh().matrix();
    xhat = Wxo_ * x + Wyo_ * y + Wso_ * s + b_.col(0);
  }
  void Linearise(const VectorXd& x, const VectorXd& y) override {
    a_.noalias() = Wxs_ * x;
    a_.noalias() += Wys_ * y;
    a_.noalias() += Wss_ * s_prev_;
    sl_.array() = a_.array().tanh();
    d1_.array() = 1.0 - sl_.array().square();
    d2_.array() = -2.0 * sl_.array() * d1_.array();
    tmp_.noalias() = Wso_ * d1_.asDiagonal();
    My_ = Wyo_;
    My_.noalias() += tmp_ * Wys_;
    Mx_ = Wxo_;
    Mx_.noalias() += tmp_ * Wxs_;
  }
  const MatrixXd& My() const override { return My_; }
  const MatrixXd* Mx() const override { return &Mx_; }
  bool Curved() const override { return true; }
  void Curvature(const VectorXd& chi, const VectorXd& eta, const VectorXd& w, VectorXd& tau) const override {
    u_.noalias() = Wso_.transpose() * chi;
    v_.noalias() = Wxs_ * eta;
    v_.noalias() += Wys_ * w;
    u_.array() *= d2_.array() * v_.array();
    tau.noalias() = Wys_.transpose() * u_;
  }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override {
    Linearise(x, y);  // from s_prev_ = the state before this step
    s_ = sl_;
    xhat.noalias() = Wxo_ * x;
    xhat.noalias() += Wyo_ * y;
    xhat.noalias() += Wso_ * s_;
    xhat += b_.col(0);
    s_prev_ = s_;  // the next map starts from this state; the linearisation stays at this point
  }
  void Learn(const VectorXd& x_prev, const VectorXd& y_prev, const VectorXd&, const VectorXd& xi) override {
    if (p_.rls_readout) {
      // RLS on the readout θ = [W^{xo} W^{yo} W^{so} b] with φ = [x; y; s; 1] (docs/equations.md "RLS" form)
      phi_ << x_prev, y_prev, s_, 1.0;
      pphi_.noalias() = P_ * phi_;
      k_ = pphi_ / (p_.forgetting + phi_.dot(pphi_));
      Wxo_.noalias() += xi * k_.head(n_).transpose();
      Wyo_.noalias() += xi * k_.segment(n_, m_).transpose();
      Wso_.noalias() += xi * k_.segment(n_ + m_, s_.size()).transpose();
      b_.col(0) += xi * k_(k_.size() - 1);
      P_.noalias() -= k_ * pphi_.transpose();
      P_ /= p_.forgetting;
      P_ = 0.5 * (P_ + P_.transpose()).eval();
      return;
    }
    if (p_.eps_a == 0.0) return;
    const double e = p_.eps_a, c = p_.clip;
    for (Eigen::Index j = 0; j < Wxo_.cols(); ++j)
      for (Eigen::Index i = 0; i < n_; ++i) Wxo_(i, j) += Clip(e * xi(i) * x_prev(j), c);
    for (Eigen::Index j = 0; j < Wyo_.cols(); ++j)
      for (Eigen::Index i = 0; i < n_; ++i) Wyo_(i, j) += Clip(e * xi(i) * y_prev(j), c);
    for (Eigen::Index j = 0; j < Wso_.cols(); ++j)
      for (Eigen::Index i = 0; i < n_; ++i) Wso_(i, j) += Clip(e * xi(i) * s_(j), c);
    for (Eigen::Index i = 0; i < n_; ++i) b_(i, 0) += Clip(e * xi(i), c);
  }
  std::vector<NamedMatrix> Parameters() const override {
    return {{"model/Wxo", &Wxo_}, {"model/Wyo", &Wyo_}, {"model/Wso", &Wso_}, {"model/b", &b_}};
  }
  bool Finite() const override {
    return Wxo_.allFinite() && Wyo_.allFinite() && Wso_.allFinite() && b_.allFinite() && s_.allFinite() &&
           P_.allFinite();
  }
  std::vector<NamedMatrix> FixedParameters() const override {
    return {{"model/Wxs", &Wxs_}, {"model/Wys", &Wys_}, {"model/Wss", &Wss_}};
  }
  const VectorXd* State() const override { return &s_; }
  void VisitState(StateArchive& a) override {
    // The reservoir's weights were drawn from the trial's generator at construction: visited, so that a
    // model built from another stream is restored too. u_ and v_ are Curvature scratch (not visited).
    a.Tag(p_.rls_readout ? "esn_model/rls" : "esn_model");
    a(Wxs_);
    a(Wys_);
    a(Wss_);
    a(Wxo_);
    a(Wyo_);
    a(Wso_);
    a(b_);
    a(P_);  // 0 × 0 without the RLS readout
    a(phi_);
    a(pphi_);
    a(k_);
    a(s_);
    a(s_prev_);
    a(a_);
    a(sl_);
    a(d1_);
    a(d2_);
    a(My_);
    a(Mx_);
    a(tmp_);
  }

 private:
  EsnModelParams p_;
  int n_, m_;
  MatrixXd Wxs_, Wys_, Wss_;      // fixed
  MatrixXd Wxo_, Wyo_, Wso_, b_;  // trained
  MatrixXd P_;                    // RLS readout
  VectorXd phi_, pphi_, k_;
  VectorXd s_, s_prev_;        // state after the last prediction, and the one it started from
  VectorXd a_, sl_, d1_, d2_;  // at the linearisation point
  mutable VectorXd u_, v_;
  MatrixXd My_, Mx_, tmp_;
};

// RTRL network (see RtrlModelParams). Map, Jacobians and curvature have the ESN's form with
// W = [W^{xs} W^{ys} W^{ss} w_0] trained, so the same formulas apply. Sensitivities
// P[i, a·K + c] = ∂h_i/∂W_ac, K = n+m+q+1: P_t = diag(d') (W^{ss} P_{t−1} + E_t), E_t[i, a·K + c] = δ_ia z_c.
class RtrlModel final : public ForwardModel {
 public:
  RtrlModel(const RtrlModelParams& p, int n, int m, Rng& rng) : p_(p), n_(n), m_(m), q_(p.units) {
    CheckShape(n, m, "rtrl model");
    if (q_ < 1) throw std::invalid_argument("rtrl model: units must be >= 1");
    K_ = n + m + q_ + 1;
    W_ = MatrixXd::Zero(q_, K_);
    for (int c = 0; c < K_; ++c) {
      const bool recurrent = c >= n + m && c < n + m + q_;
      const double r = recurrent ? p_.init_scale / std::sqrt(static_cast<double>(q_)) : p_.init_scale;
      for (int i = 0; i < q_; ++i) W_(i, c) = c == K_ - 1 ? 0.0 : rng.Uniform(-r, r);
    }
    V_ = MatrixXd::Zero(n, q_);
    Wxo_ = MatrixXd::Zero(n, n);
    Wyo_ = p_.a_init * MatrixXd::Identity(n, m);
    b_ = MatrixXd::Zero(n, 1);
    h_ = VectorXd::Zero(q_);
    z_ = VectorXd::Zero(K_);
    P_ = MatrixXd::Zero(q_, q_ * K_);
    Pn_ = MatrixXd::Zero(q_, q_ * K_);
    grad_ = MatrixXd::Zero(q_, K_);
    d1_ = VectorXd::Zero(q_);
    d2_ = VectorXd::Zero(q_);
    u_ = VectorXd::Zero(q_);
    v_ = VectorXd::Zero(q_);
    My_ = Wyo_;
    Mx_ = Wxo_;
  }
  int n() const override { return n_; }
  int m() const override { return m_; }
  void Map(const VectorXd& x, const VectorXd& y, VectorXd& xhat) const override {
    VectorXd z(K_);
    z << x, y, h_, 1.0;
    const VectorXd h = (W_ * z).array().tanh().matrix();
    xhat = Wxo_ * x + Wyo_ * y + V_ * h + b_.col(0);
  }
  void Linearise(const VectorXd& x, const VectorXd& y) override {
    z_ << x, y, h_, 1.0;
    hl_ = (W_ * z_).array().tanh().matrix();
    d1_.array() = 1.0 - hl_.array().square();
    d2_.array() = -2.0 * hl_.array() * d1_.array();
    const MatrixXd vd = V_ * d1_.asDiagonal();
    My_ = Wyo_ + vd * W_.middleCols(n_, m_);
    Mx_ = Wxo_ + vd * W_.leftCols(n_);
  }
  const MatrixXd& My() const override { return My_; }
  const MatrixXd* Mx() const override { return &Mx_; }
  bool Curved() const override { return true; }
  void Curvature(const VectorXd& chi, const VectorXd& eta, const VectorXd& w, VectorXd& tau) const override {
    u_.noalias() = V_.transpose() * chi;
    v_.noalias() = W_.leftCols(n_) * eta;
    v_.noalias() += W_.middleCols(n_, m_) * w;
    u_.array() *= d2_.array() * v_.array();
    tau.noalias() = W_.middleCols(n_, m_).transpose() * u_;
  }
  void Predict(const VectorXd& x, const VectorXd& y, VectorXd& xhat) override {
    Linearise(x, y);  // z_ = [x; y; h_{t−1}; 1], hl_ = h_t
    // P_t = diag(d') (W^{ss} P_{t−1} + E_t)
    Pn_.noalias() = W_.middleCols(n_ + m_, q_) * P_;
    for (int i = 0; i < q_; ++i) Pn_.block(i, i * K_, 1, K_) += z_.transpose();
    Pn_ = d1_.asDiagonal() * Pn_;
    P_.swap(Pn_);
    h_ = hl_;
    x_in_ = x;
    y_in_ = y;
    xhat = Wxo_ * x + Wyo_ * y + V_ * h_ + b_.col(0);
  }
  void Learn(const VectorXd&, const VectorXd&, const VectorXd&, const VectorXd& xi) override {
    // ∂(½‖ξ‖²)/∂W_ac = −Σ_i (Vᵀξ)_i P[i, a·K + c]
    const VectorXd g = V_.transpose() * xi;
    const Eigen::RowVectorXd flat = -(g.transpose() * P_);
    for (int a = 0; a < q_; ++a) grad_.row(a) = flat.segment(a * K_, K_);
    if (p_.eps_a == 0.0) return;
    const double e = p_.eps_a, c = p_.clip;
    for (int col = 0; col < K_; ++col)
      for (int a = 0; a < q_; ++a) W_(a, col) += Clip(-e * grad_(a, col), c);
    for (int j = 0; j < q_; ++j)
      for (int i = 0; i < n_; ++i) V_(i, j) += Clip(e * xi(i) * h_(j), c);
    for (int j = 0; j < n_; ++j)
      for (int i = 0; i < n_; ++i) Wxo_(i, j) += Clip(e * xi(i) * x_in_(j), c);
    for (int j = 0; j < m_; ++j)
      for (int i = 0; i < n_; ++i) Wyo_(i, j) += Clip(e * xi(i) * y_in_(j), c);
    for (int i = 0; i < n_; ++i) b_(i, 0) += Clip(e * xi(i), c);
  }
  std::vector<NamedMatrix> Parameters() const override {
    return {{"model/W", &W_}, {"model/V", &V_}, {"model/Wxo", &Wxo_}, {"model/Wyo", &Wyo_}, {"model/b", &b_}};
  }
  const VectorXd* State() const override { return &h_; }
  bool Finite() const override {
    return W_.allFinite() && V_.allFinite() && Wxo_.allFinite() && Wyo_.allFinite() && b_.allFinite() &&
           h_.allFinite() && P_.allFinite();
  }
  const MatrixXd& LastGradient() const { return grad_; }
  void VisitState(StateArchive& a) override {
    // W_ was drawn from the trial's generator at construction: visited with the rest. u_ and v_ are
    // Curvature scratch (not visited); Pn_ is rewritten before it is read, visited anyway.
    a.Tag("rtrl_model");
    a(W_);
    a(V_);
    a(Wxo_);
    a(Wyo_);
    a(b_);
    a(h_);
    a(z_);
    a.Resizable(hl_);  // hl_, x_in_, y_in_: empty until the first Linearise / Predict
    a.Resizable(x_in_);
    a.Resizable(y_in_);
    a(P_);
    a(Pn_);
    a(grad_);
    a(d1_);
    a(d2_);
    a(My_);
    a(Mx_);
  }

 private:
  RtrlModelParams p_;
  int n_, m_, q_, K_ = 0;
  MatrixXd W_, V_, Wxo_, Wyo_, b_;
  VectorXd h_, z_, hl_, x_in_, y_in_;
  MatrixXd P_, Pn_, grad_;
  VectorXd d1_, d2_;
  mutable VectorXd u_, v_;
  MatrixXd My_, Mx_;
};

}  // namespace

Eigen::MatrixXd RtrlLastGradient(const ForwardModel& model) {
  const auto* r = dynamic_cast<const RtrlModel*>(&model);
  if (!r) throw std::invalid_argument("RtrlLastGradient: not an RTRL model");
  return r->LastGradient();
}

std::unique_ptr<ForwardModel> MakeRtrlModel(const RtrlModelParams& p, int n, int m, Rng& rng) {
  return std::make_unique<RtrlModel>(p, n, m, rng);
}

double SpectralRadius(const MatrixXd& w) {
  if (w.rows() == 0) return 0.0;
  Eigen::EigenSolver<MatrixXd> es(w, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

std::unique_ptr<ForwardModel> MakeLinearModel(const LinearModelParams& p, int n, int m) {
  return std::make_unique<LinearModel>(p, n, m);
}
std::unique_ptr<ForwardModel> MakeRlsModel(const RlsModelParams& p, int n, int m) {
  return std::make_unique<RlsModel>(p, n, m);
}
std::unique_ptr<ForwardModel> MakeLwrModel(const LwrModelParams& p, int n, int m) {
  if (p.kernel == "motor") return std::make_unique<LwrModel>(p, n, m);
  if (p.kernel == "sensor") return std::make_unique<LwrSensorModel>(p, n, m);
  throw std::invalid_argument("lwr model: kernel must be \"motor\" or \"sensor\" (got \"" + p.kernel + "\")");
}
std::unique_ptr<ForwardModel> MakeLwrReferenceModel(const LwrModelParams& p, int n, int m) {
  if (p.kernel != "motor")
    throw std::invalid_argument("lwr reference model: only kernel \"motor\" has one (got \"" + p.kernel + "\")");
  return std::make_unique<LwrReferenceModel>(p, n, m);
}
std::unique_ptr<ForwardModel> MakeEsnModel(const EsnModelParams& p, int n, int m, Rng& rng) {
  return std::make_unique<EsnModel>(p, n, m, rng);
}

}  // namespace homeo::learners
