#pragma once
// Forward models of the sensorimotor loop (thesis Ch. 3-4): x̂_{t+1} = M(x_t, y_t). The
// homeokinetic controller is generic over them: it needs the model's one-step map, its
// Jacobians M_x = ∂M/∂x and M_y = ∂M/∂y at the point of the last prediction, and (for models
// whose Jacobians depend on y) one contraction of their derivatives with respect to y.

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/controller.h"
#include "homeo/learners/state.h"

namespace homeo::learners {

class ForwardModel {
 public:
  virtual ~ForwardModel() = default;
  virtual int n() const = 0;  ///< sensors
  virtual int m() const = 0;  ///< motors

  /// The one-step map x̂ = M(x, y) from the model's current internal state (for a reservoir: the
  /// state the next prediction starts from); changes nothing.
  virtual void Map(const Eigen::VectorXd& x, const Eigen::VectorXd& y, Eigen::VectorXd& xhat) const = 0;
  /// Sets the linearisation point (x, y) (from the current internal state): M_x, M_y and the
  /// curvature below refer to it afterwards.
  virtual void Linearise(const Eigen::VectorXd& x, const Eigen::VectorXd& y) = 0;
  /// n×m, ∂M/∂y at the linearisation point.
  virtual const Eigen::MatrixXd& My() const = 0;
  /// n×n, ∂M/∂x at the linearisation point, or null when M does not depend on x.
  virtual const Eigen::MatrixXd* Mx() const = 0;
  /// True if M_x or M_y depend on y (then Curvature is not zero).
  virtual bool Curved() const { return false; }
  /// τ_k = χᵀ (∂M_x/∂y_k) η + χᵀ (∂M_y/∂y_k) w for k = 1..m at the linearisation point.
  virtual void Curvature(const Eigen::VectorXd& chi, const Eigen::VectorXd& eta, const Eigen::VectorXd& w,
                         Eigen::VectorXd& tau) const {
    (void)chi, (void)eta, (void)w;
    tau.setZero();
  }

  /// Predicts x̂_{t+1} = M(x_t, y_t), advances the internal state (a reservoir) to time t and
  /// linearises there.
  virtual void Predict(const Eigen::VectorXd& x, const Eigen::VectorXd& y, Eigen::VectorXd& xhat) = 0;
  /// Learns from the last transition: the prediction made at (x_prev, y_prev) missed x_t by
  /// ξ = x_t − x̂_t. Called after the controller's update, before the next Predict.
  virtual void Learn(const Eigen::VectorXd& x_prev, const Eigen::VectorXd& y_prev, const Eigen::VectorXd& x,
                     const Eigen::VectorXd& xi) = 0;

  /// Learned parameters, snapshotted into the trajectory ("model/A", ...).
  virtual std::vector<NamedMatrix> Parameters() const = 0;
  /// Fixed random parameters (an ESN's reservoir), for tests and analysis.
  virtual std::vector<NamedMatrix> FixedParameters() const { return {}; }
  /// Internal state (a reservoir's activations after the last prediction); null if stateless.
  virtual const Eigen::VectorXd* State() const { return nullptr; }
  virtual bool Finite() const = 0;
  /// Saves or loads the model's whole mutable state (learned and random parameters, internal state,
  /// what the last linearisation left for Jacobians and curvature), homeo/learners/state.h; pointers
  /// from Parameters() stay valid.
  virtual void VisitState(StateArchive& a) = 0;
};

/// Linear motor-space model x̂ = A y + b (+ S x), gradient descent (thesis eqs 3.19, 3.31, 3.32
/// per docs/equations.md), each update element clipped to ±clip (0: none).
struct LinearModelParams {
  double eps_a = 0.1;
  double a_init = 1.0;
  double b_init = 0.0;
  bool extended = false;
  double s_init = 0.05;
  double clip = 0.1;
  double damping = 0.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("eps_a", eps_a, 0, 100, "", "model learning rate ε_A (0 freezes A, b and S)");
    v.Real("a_init", a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
    v.Real("b_init", b_init, -10, 10, "", "initial model bias b_0 = b_init·1");
    v.Bool("extended", extended, "extended model x̂ = A·y + b + S·x");
    v.Real("s_init", s_init, -10, 10, "", "initial S_0 = s_init·I (n×n), extended model only");
    v.Real("clip", clip, 0, 100, "", "each element of ΔA, Δb, ΔS is clipped to ±clip per step (0: off)");
    v.Real("damping", damping, 0, 0.1, "",
           "model damping d, while the model learns: A += clip(d·(a_init·I − A)³) (cube elementwise), and the "
           "updates of S and b gain the decay terms −10·d·S and −d·b (0: off; 1e-5: the reference simulator's "
           "default)");
  }
};

/// Recursive least squares for the motor-space map x̂ = A y + b (bias by an augmented constant
/// input), forgetting factor λ, P₀ = δ⁻¹ I (thesis Sec 4.2.1.1, standard form per docs/equations.md).
struct RlsModelParams {
  double forgetting = 0.999;
  double delta = 0.01;
  double a_init = 1.0;
  double eps_a = 1.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("forgetting", forgetting, 1e-3, 1, "", "RLS forgetting factor λ (1: none; < 1 tracks a changing map)");
    v.Real("delta", delta, 1e-9, 1e6, "", "initial inverse correlation P_0 = I/δ");
    v.Real("a_init", a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
    v.Real("eps_a", eps_a, 0, 100, "",
           "step scale: θ += eps_a·ξ·kᵀ (1: plain RLS; the thesis's Ch. 4 program: its ε_A, with forgetting 1 and "
           "delta 0.001, docs/equations.md \"RLS\")");
  }
};

/// Locally weighted regression (thesis Sec 4.2.1.2, eq 4.2; docs/equations.md "LWR model") in one of two
/// forms, chosen by `kernel`:
///  - "motor" (default, homeo's corrected form): for a query y, sample k of the last `window` samples
///    weighs w_k = exp(−‖y − y_k‖²/(2σ²)); θ = [A b]ᵀ solves the weighted ridge problem
///    (Σ w_k φ_k φ_kᵀ + λI) θ = Σ w_k φ_k x_kᵀ + λ θ₀ with φ = [y; 1] and the prior θ₀ = [a_init·I 0]ᵀ
///    (what the model predicts before it has data); x̂ = θᵀ φ_q. M_y is the exact derivative of that
///    prediction (weights included); the curvature is its exact Hessian-vector product, from the same
///    weighted sums (docs/equations.md "LWR model"; no extra fits).
///  - "sensor" (the thesis author's Ch. 4 program's form): for a query x, sample k weighs
///    w_k = exp(−‖x − x_k‖/(2·sigma_sq)) (sensor-space distance, not squared);
///    A = ((YᵀWY)⁺ YᵀWX)ᵀ with no intercept and no ridge, x̂ = A y; in the motor directions the weighted
///    samples do not span (all of them before any data) A keeps the prior a_init·I. M_y = A, no
///    curvature; M_x = s_fixed·I (not part of the prediction) or none. Samples are forward pairs
///    (y_{t−1}, x_t), or with same_step_pairs the program's (x_t, y_t = g(C x_t + h)).
struct LwrModelParams {
  std::string kernel = "motor";
  int window = 2000;
  double sigma = 0.5;
  double ridge = 1e-3;
  double a_init = 1.0;
  double sigma_sq = 0.2;
  bool same_step_pairs = false;
  double s_fixed = 0.0;

  bool SensorKernel() const { return kernel == "sensor"; }

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Choice("kernel", kernel, {"motor", "sensor"},
             "the form: \"motor\", homeo's corrected LWR (kernel on the squared motor-space distance, ridge towards "
             "the prior, intercept, exact M_y with curvature; keys sigma, ridge); \"sensor\", the thesis author's "
             "Ch. 4 program's form (kernel on the unsquared sensor-space distance, A = ((YᵀWY)⁺YᵀWX)ᵀ without "
             "intercept or ridge, M_y = A; keys sigma_sq, same_step_pairs, s_fixed); docs/equations.md \"LWR model\"");
    v.Int("window", window, 1, 100000, "samples", "both forms: ω, the last ω samples are kept and weighted");
    v.Real("sigma", sigma, 1e-3, 100, "",
           "motor kernel: Gaussian kernel width σ in motor space: w = exp(−‖y − y_k‖²/(2σ²))");
    v.Real("ridge", ridge, 1e-9, 1e6, "", "motor kernel: ridge λ, towards the prior A = a_init·I, b = 0");
    v.Real("a_init", a_init, -10, 10, "",
           "both forms: prior slope (the prediction x̂ = a_init·y before any data; sensor kernel: also the slope "
           "along motor directions the weighted samples do not span)");
    v.Real("sigma_sq", sigma_sq, 1e-6, 1e4, "",
           "sensor kernel: σ² in w = exp(−‖x − x_k‖/(2σ²)), the distance not squared (the program's value: 0.2)");
    v.Bool("same_step_pairs", same_step_pairs,
           "sensor kernel: store each sensor vector x_t with the motor vector y_t = g(C x_t + h) computed from it (the "
           "program's pairing) instead of the forward pair (y_{t−1}, x_t)");
    v.Real("s_fixed", s_fixed, -10, 10, "",
           "sensor kernel: fixed M_x = s_fixed·I in L = A G′C + M_x, not in the prediction x̂ = A y (0: no M_x; the "
           "program's extended model: 0.05)");
  }
};

/// Echo-state network (thesis Sec 4.2.2.1, eqs 4.3-4.4 with docs/equations.md): reservoir
/// s_t = tanh(W^{xs} x_t + W^{ys} y_t + W^{ss} s_{t−1}) with fixed random weights, output
/// x̂ = W^{xo} x + W^{yo} y + W^{so} s learned online by gradient descent.
struct EsnModelParams {
  int units = 100;
  double connectivity = 0.1;
  double spectral_radius = 0.9;
  double input_scaling = 0.5;
  double eps_a = 0.01;
  double a_init = 1.0;
  double clip = 0.1;
  bool rls_readout = false;
  double forgetting = 0.9999;
  double delta = 0.01;
  double xo_init = 0.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Int("units", units, 1, 2000, "", "reservoir size p");
    v.Real("connectivity", connectivity, 1e-3, 1, "", "fraction of non-zero reservoir weights W^ss");
    v.Real("spectral_radius", spectral_radius, 0, 2, "", "W^ss is scaled to this spectral radius (< 1: echo states)");
    v.Real("input_scaling", input_scaling, 0, 10, "", "input weights W^xs, W^ys uniform in ±input_scaling");
    v.Real("eps_a", eps_a, 0, 100, "", "learning rate of the output weights W^xo, W^yo, W^so and bias b");
    v.Real("a_init", a_init, -10, 10, "", "initial W^yo = a_init·I; W^so and b start at 0");
    v.Real("xo_init", xo_init, -10, 10, "",
           "initial W^xo = xo_init·I (0: the output starts as x̂ = a_init·y; the thesis's Ch. 4 program: 1, "
           "x̂ = x + y, with input_scaling 1)");
    v.Real("clip", clip, 0, 100, "", "each element of an output-weight update is clipped to ±clip per step (0: off)");
    v.Bool("rls_readout", rls_readout,
           "learn the output weights by RLS instead of gradient descent (eps_a, clip unused)");
    v.Real("forgetting", forgetting, 1e-3, 1, "", "RLS readout: forgetting factor λ");
    v.Real("delta", delta, 1e-9, 1e6, "", "RLS readout: P_0 = I/δ");
  }
};

/// Fully connected recurrent network trained by real-time recurrent learning (thesis Sec 4.2.2.2
/// and 4.5.2, docs/equations.md): hidden units h_t = tanh(W [x_t; y_t; h_{t−1}; 1]), linear outputs
/// x̂ = W^{xo} x + W^{yo} y + V h + b (no output feedback, the thesis's modification). All of
/// W, V, W^{xo}, W^{yo}, b descend the gradient of ½‖ξ‖²; W's through the RTRL sensitivities
/// ∂h/∂W, which cost O(q⁴) per step.
struct RtrlModelParams {
  int units = 15;
  double eps_a = 0.01;
  double init_scale = 0.5;
  double a_init = 1.0;
  double clip = 0.1;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Int("units", units, 1, 200, "", "hidden units q (cost per step grows as q⁴)");
    v.Real("eps_a", eps_a, 0, 100, "", "learning rate of every weight (RTRL for the recurrent ones)");
    v.Real("init_scale", init_scale, 0, 10, "",
           "initial input weights uniform in ±init_scale, recurrent weights in ±init_scale/√q");
    v.Real("a_init", a_init, -10, 10, "", "initial direct motor-to-output weights W^yo = a_init·I");
    v.Real("clip", clip, 0, 100, "", "each element of a weight update is clipped to ±clip per step (0: off)");
  }
};

std::unique_ptr<ForwardModel> MakeLinearModel(const LinearModelParams& p, int n, int m);
std::unique_ptr<ForwardModel> MakeRlsModel(const RlsModelParams& p, int n, int m);
std::unique_ptr<ForwardModel> MakeLwrModel(const LwrModelParams& p, int n, int m);
/// Today's implementation of the motor-kernel LWR model before its one-pass form, for tests and
/// benchmarks: the same model, its curvature by central differences of M_y (1 + 2m full fits per
/// controller step). Throws unless p.kernel is "motor".
std::unique_ptr<ForwardModel> MakeLwrReferenceModel(const LwrModelParams& p, int n, int m);
/// The reservoir's random weights come from rng (the trial's generator).
std::unique_ptr<ForwardModel> MakeEsnModel(const EsnModelParams& p, int n, int m, Rng& rng);

/// The recurrent weights are drawn from rng (the trial's generator).
std::unique_ptr<ForwardModel> MakeRtrlModel(const RtrlModelParams& p, int n, int m, Rng& rng);
/// For tests: the gradient of ½‖ξ‖² with respect to the RTRL model's W (q × (n+m+q+1)) from its
/// last Learn (computed also when eps_a = 0); throws if `model` is not an RTRL model.
Eigen::MatrixXd RtrlLastGradient(const ForwardModel& model);

/// Largest |eigenvalue| of a square matrix (for tests and the ESN's scaling).
double SpectralRadius(const Eigen::MatrixXd& w);

}  // namespace homeo::learners
