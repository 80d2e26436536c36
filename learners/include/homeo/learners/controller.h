#pragma once
// Controller interface: one call per control step, sensors in, motors out.
// Learners never include ODE or robots; they see only vectors.

#include <Eigen/Dense>
#include <limits>
#include <string>
#include <vector>

namespace homeo::learners {

/// A named matrix the trial records periodically ("controller/C", "model/A", ...).
struct NamedMatrix {
  std::string name;              ///< HDF5 dataset path relative to the file root, e.g. "controller/C".
  const Eigen::MatrixXd* value;  ///< Points into the learner's state; valid while it lives.
};

/// A scalar signal of the controller recorded with every trajectory row ("learning_gain").
struct SignalRef {
  std::string name;     ///< dataset "controller/<name>"
  const double* value;  ///< points into the controller's state
};

/// Base class of every controller. Parameters are immutable after construction; everything
/// that changes during a trial lives in the object's state and is reset by its constructor.
class Controller {
 public:
  virtual ~Controller() = default;

  /// One control step at time t: observe sensors x_t (size n), learn from the transition
  /// (x_{t-1}, y_{t-1}) -> x_t, and write motor commands y_t (size m, each in [-1, 1]).
  virtual void Step(const Eigen::VectorXd& x, Eigen::VectorXd& y) = 0;

  /// Prediction x̂_{t+1} made at the last Step (size n); NaN components if it has no model.
  virtual const Eigen::VectorXd& Prediction() const = 0;

  /// ‖ξ_t‖² = ‖x_t − x̂_t‖² of the last Step; NaN when undefined (no model, or first step).
  virtual double PredictionError() const = 0;

  /// Time-loop error ηᵀη of the last update (thesis eq 3.13); NaN for controllers without one.
  virtual double TimeLoopError() const { return std::numeric_limits<double>::quiet_NaN(); }

  /// Parameter matrices to snapshot into the trajectory file (pointers stay valid).
  virtual std::vector<NamedMatrix> Parameters() const = 0;

  /// Scalar signals recorded per trajectory row (none by default).
  virtual std::vector<SignalRef> Signals() const { return {}; }

  /// False once any parameter or internal signal is NaN/Inf.
  virtual bool Finite() const = 0;
};

}  // namespace homeo::learners
