#pragma once
// Standard homeokinetic controller (thesis Sec 3.2.3), generic over its forward model
// (homeo/learners/model.h); with the linear motor-space model x̂_{t+1} = A y_t + b (+ S x_t when
// extended) the update rules are those of docs/equations.md.

#include <Eigen/Dense>
#include <limits>
#include <memory>

#include "homeo/learners/controller.h"
#include "homeo/learners/model.h"

namespace homeo::learners {

class HomeokineticKernel;  // the step's arithmetic for one (n, m), homeokinetic.cc

/// Parameters of the homeokinetic controller and its linear model. Defaults follow docs/equations.md
/// (LpzRobots' regularisation); every field is a spec key (controller.* / model.*).
struct HomeokineticParams {
  int n = 1;  ///< sensors
  int m = 1;  ///< motors
  // controller.*
  double eps_c = 0.1;
  bool learn_bias = true;
  double c_init = 1.0;
  double h_init = 0.0;
  double pinv_lambda = 1e-6;
  double clip_c = 0.05;
  bool log_error = false;
  double cause_aware = 0.0;  ///< c: the model learns from ŷ = y + c·M_y⁺ξ instead of y
  double damping = 0.0;      ///< d: C += clip(d·(c_native·I − C)³) per step (elementwise cube)
  double c_native = 1.2;     ///< the matrix the C damping pulls towards, c_native·I
  double learn_start = 0.0;  ///< s of simulated time before C, h and the model start learning
  /// learn_start in control steps (set by whoever knows the control period; not a spec key).
  long learn_start_steps = 0;
  /// The step's arithmetic in DirectKernel (plain loops, Cholesky); false: in EigenKernel, the
  /// implementation up to homeo-model-4, the reference tests and benchmarks compare it with (not a
  /// spec key; homeokinetic.cc, docs/performance.md).
  bool direct_kernel = true;
  // model.*
  double eps_a = 0.1;      ///< model learning rate ε_A (0 freezes A, b, S)
  double a_init = 1.0;     ///< A₀ = a_init · I (n×m)
  double b_init = 0.0;     ///< b₀ = b_init · 1
  bool extended = false;   ///< use x̂ = A y + b + S x
  double s_init = 0.05;    ///< S₀ = s_init · I (n×n), only when extended
  double clip_a = 0.1;     ///< |ΔA_ij|, |Δb_i|, |ΔS_ij| clipped to this per step (0 = none)
  double damping_a = 0.0;  ///< model damping (LinearModelParams::damping)

  /// The linear model's part of these parameters.
  LinearModelParams Linear() const { return {eps_a, a_init, b_init, extended, s_init, clip_a, damping_a}; }

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("eps_c", eps_c, 0, 100, "", "controller learning rate ε_C (0 freezes C and h)");
    v.Bool("learn_bias", learn_bias, "learn the controller bias h");
    v.Real("c_init", c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
    v.Real("h_init", h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
    v.Real("pinv_lambda", pinv_lambda, 0, 1, "", "λ added to L·Lᵀ in the pseudo-inverse L⁺ = Lᵀ(L·Lᵀ + λI)⁻¹");
    v.Real("clip", clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
    v.Bool("log_error", log_error, "logarithmic error: scale the controller update by 0.1/(ηᵀη + 0.001)");
    v.Real("cause_aware", cause_aware, 0, 1, "",
           "cause-aware model update: the model learns from ŷ = y + c·M_y⁺ξ, M_y⁺ the pseudo-inverse of the model's "
           "motor Jacobian (0: off; 0.01: the reference simulator's default with the extended model)");
    v.Real("damping", damping, 0, 0.1, "",
           "controller damping d: each step C += clip(d·(c_native·I − C)³), the cube elementwise (0: off; 1e-5: the "
           "reference simulator's default)");
    v.Real("c_native", c_native, -10, 10, "", "the controller damping pulls C towards c_native·I");
    v.Real("learn_start", learn_start, 0, 1e6, "s",
           "simulated time before the controller and its model start learning (thesis Figs 3.4-3.6: 7 s); until "
           "then C, h and the model keep their initial values");
  }
};

/// Intermediate quantities of the last controller update, exposed for tests and recording.
struct HomeokineticSignals {
  Eigen::MatrixXd L;     ///< n×n Jacobian M_y G' C + M_x (linear model: A G' C (+ S))
  Eigen::VectorXd xi;    ///< n, prediction error ξ_t
  Eigen::VectorXd eta;   ///< n, η = L⁺ ξ
  Eigen::VectorXd chi;   ///< n, χ = (Lᵀ)⁺ η
  Eigen::VectorXd mu;    ///< m, μ = G' M_yᵀ χ
  Eigen::VectorXd zeta;  ///< m, ζ = C η
  Eigen::VectorXd tau;   ///< m, the model's curvature term (zero for motor-space models)
  double tle = 0.0;      ///< time-loop error E = ηᵀη (NaN before the first update)
};

/// Homeokinetic controller y = tanh(C x + h) with a forward model; one object per trial.
class HomeokineticController final : public Controller {
 public:
  /// With the linear model of p's model.* fields.
  explicit HomeokineticController(const HomeokineticParams& p);
  /// With the given model (its n and m must match p's); the model.* fields of p are unused.
  HomeokineticController(const HomeokineticParams& p, std::unique_ptr<ForwardModel> model);
  ~HomeokineticController() override;

  void Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) override;
  const Eigen::VectorXd& Prediction() const override { return xhat_next_; }
  double PredictionError() const override { return pred_error_; }
  std::vector<NamedMatrix> Parameters() const override;
  bool Finite() const override;

  // State access (read-only) for tests and analysis.
  const Eigen::MatrixXd& C() const { return C_; }
  const Eigen::MatrixXd& h() const { return h_; }  ///< m×1
  /// The model's matrices "model/A", "model/b" (n×1), "model/S" (zero when it has none).
  const Eigen::MatrixXd& A() const { return ModelMatrix("model/A"); }
  const Eigen::MatrixXd& b() const { return ModelMatrix("model/b"); }
  const Eigen::MatrixXd& S() const;
  ForwardModel& model() { return *model_; }
  const HomeokineticSignals& signals() const { return sig_; }
  /// ηᵀη of the last update (NaN before the first).
  double TimeLoopError() const override { return have_update_ ? sig_.tle : std::numeric_limits<double>::quiet_NaN(); }
  /// Saves or loads C, h, the previous step, the prediction, the counters, the last update's
  /// signals and the model's state (homeo/learners/state.h). The kernel keeps nothing between steps.
  void VisitState(StateArchive& a);

  /// Unclipped, unscaled controller gradient step for the given quantities:
  /// dC = ε_C (μ ηᵀ − 2 (μ ⊙ ζ ⊙ y) xᵀ), dh = −2 ε_C (μ ⊙ ζ ⊙ y), with L built from (C, h, A, S)
  /// at x. Pure function, used by Step and by the finite-difference tests.
  static void ControllerGradient(const Eigen::MatrixXd& C, const Eigen::VectorXd& h, const Eigen::MatrixXd& A,
                                 const Eigen::MatrixXd* S, const Eigen::VectorXd& x, const Eigen::VectorXd& xi,
                                 double eps_c, double lambda, Eigen::MatrixXd& dC, Eigen::VectorXd& dh,
                                 HomeokineticSignals* sig = nullptr);

  /// The same for any model: linearises `model` at (x, tanh(C x + h)) and returns the unclipped
  /// step −(ε_C/2)·∂E/∂(C, h) of the time-loop error E = ηᵀη, including the model's curvature.
  static void ModelGradient(const Eigen::MatrixXd& C, const Eigen::VectorXd& h, ForwardModel& model,
                            const Eigen::VectorXd& x, const Eigen::VectorXd& xi, double eps_c, double lambda,
                            Eigen::MatrixXd& dC, Eigen::VectorXd& dh, HomeokineticSignals* sig = nullptr);

 private:
  const Eigen::MatrixXd& ModelMatrix(const char* name) const;
  HomeokineticParams p_;
  std::unique_ptr<ForwardModel> model_;
  Eigen::MatrixXd C_, h_, S_zero_;
  Eigen::VectorXd x_prev_, y_prev_, xhat_next_;
  bool have_prev_ = false;
  long steps_ = 0;            ///< Step calls so far
  bool have_update_ = false;  ///< sig_ holds an update
  double pred_error_;
  HomeokineticSignals sig_;
  std::unique_ptr<HomeokineticKernel> kernel_;  ///< the gradient, update and output for (n, m)
  // preallocated outputs of the kernel
  Eigen::MatrixXd dC_;
  Eigen::VectorXd dh_;
  Eigen::VectorXd yhat_;  ///< m, the cause-aware model target ŷ = y + c·M_y⁺ξ
};

}  // namespace homeo::learners
