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
  double eps_c = 0.01;   ///< ε_C
  int theta = 5;         ///< θ, steps between the compared errors (≥ 1)
  double tau = 10.0;     ///< τ, averaging time constant in steps (≥ 1)
  bool explore = true;   ///< exploratory factor f = 1/(|D| + δ)
  double delta = 0.01;   ///< δ
  double c_init = 1.0;   ///< C₀ = c_init · I
  double h_init = 0.0;   ///< h₀ = h_init · 1
  double clip_c = 0.05;  ///< |ΔC_ij|, |Δh_i| per step (0: none)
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
