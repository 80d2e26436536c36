#pragma once
// Coloured-noise controller (thesis Sec 4.4, formula per docs/equations.md eq 4.20): the parameters of
// y = tanh(C x + h) are coloured noise, no model. Every element c of C and h follows
//   c_{t+1} = (1 − 1/τ) c_t + n_t / √τ,  n_t uniform in (−amplitude, amplitude),
// τ ≥ 1 in control steps (τ = 1: white; larger: more strongly coloured). Stationary lag-1
// autocorrelation 1 − 1/τ, variance (amplitude²/3) · τ/(2τ − 1).

#include <Eigen/Dense>

#include "homeo/core/rng.h"
#include "homeo/learners/controller.h"

namespace homeo::learners {

struct ColouredNoiseParams {
  int n = 1, m = 1;
  double tau = 10.0;
  double amplitude = 1.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("tau", tau, 1, 1e7, "steps",
           "colour τ: every element c of C and h follows c ← (1 − 1/τ)c + n/√τ (1: white noise)");
    v.Real("amplitude", amplitude, 0, 100, "", "n uniform in ±amplitude");
  }
};

class ColouredNoiseController final : public Controller {
 public:
  /// Draws from rng (the trial's generator); starts from C = h = 0.
  ColouredNoiseController(const ColouredNoiseParams& p, Rng& rng);
  void Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) override;
  /// No model: the prediction is NaN in every component, the prediction error NaN.
  const Eigen::VectorXd& Prediction() const override { return nan_; }
  double PredictionError() const override { return std::numeric_limits<double>::quiet_NaN(); }
  std::vector<NamedMatrix> Parameters() const override;
  bool Finite() const override { return C_.allFinite() && h_.allFinite(); }
  const Eigen::MatrixXd& C() const { return C_; }

  /// Theoretical stationary variance and lag-1 autocorrelation of each parameter.
  static double Variance(const ColouredNoiseParams& p) {
    return p.amplitude * p.amplitude / 3 * p.tau / (2 * p.tau - 1);
  }
  static double Lag1(const ColouredNoiseParams& p) { return 1 - 1 / p.tau; }

 private:
  ColouredNoiseParams p_;
  Rng& rng_;
  Eigen::MatrixXd C_, h_;
  Eigen::VectorXd nan_;
  double rho_, gain_;
};

}  // namespace homeo::learners
