#pragma once
// Curiosity controller (thesis Sec 3.3, signs per docs/equations.md): y = tanh(C x + h) ascends the
// learning gain D_t = ⟨E_{t−θ}⟩ − ⟨E_t⟩ of its forward model, E = ‖ξ‖², ⟨·⟩ an exponential
// average with time constant τ:
//   ΔC = f ε_C (μ_t x_{t−1}ᵀ − μ_{t−θ} x_{t−θ−1}ᵀ),  Δh = f ε_C (μ_t − μ_{t−θ}),
//   μ_t = G'_{t−1} M_yᵀ ξ_t,  f = 1/(|D_t| + δ) with the exploratory factor, else 1.
// The model learns every step with its own rule; any ForwardModel works.

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "homeo/learners/controller.h"
#include "homeo/learners/model.h"

namespace homeo::learners {

struct CuriosityParams {
  int n = 1, m = 1;
  double eps_c = 0.01;
  int theta = 5;
  double tau = 10.0;
  bool explore = true;
  double delta = 0.01;
  double c_init = 1.0;
  double h_init = 0.0;
  double clip_c = 0.05;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("eps_c", eps_c, 0, 100, "", "controller learning rate ε_C (ascent on the learning gain)");
    v.Int("theta", theta, 1, 100000, "steps", "θ: the learning gain compares ⟨E⟩ now with ⟨E⟩ θ steps ago");
    v.Real("tau", tau, 1, 1e6, "steps", "τ: time constant of the sliding average ⟨E⟩ of the prediction error");
    v.Bool("explore", explore, "exploratory factor: scale the update by f = 1/(|D| + δ)");
    v.Real("delta", delta, 1e-9, 1e3, "", "δ in the exploratory factor");
    v.Real("c_init", c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
    v.Real("h_init", h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
    v.Real("clip", clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
  }
};

class CuriosityController final : public Controller {
 public:
  CuriosityController(const CuriosityParams& p, std::unique_ptr<ForwardModel> model);
  void Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) override;
  const Eigen::VectorXd& Prediction() const override { return xhat_next_; }
  double PredictionError() const override { return pred_error_; }
  std::vector<NamedMatrix> Parameters() const override;
  /// "learning_gain" D_t and "mean_error" ⟨E_t⟩.
  std::vector<SignalRef> Signals() const override { return {{"learning_gain", &gain_}, {"mean_error", &mean_error_}}; }
  bool Finite() const override;
  double LearningGain() const { return gain_; }
  const Eigen::MatrixXd& C() const { return C_; }

 private:
  CuriosityParams p_;
  std::unique_ptr<ForwardModel> model_;
  Eigen::MatrixXd C_, h_;
  Eigen::VectorXd x_prev_, y_prev_, xhat_next_, xi_, gp_;
  bool have_prev_ = false;
  double pred_error_, gain_ = 0.0, mean_error_ = 0.0;
  std::int64_t updates_ = 0;
  // Ring buffers of the last θ+1 values of μ_t, x_{t−1} and ⟨E_t⟩.
  std::vector<Eigen::VectorXd> mu_hist_, x_hist_;
  std::vector<double> e_hist_;
};

}  // namespace homeo::learners
