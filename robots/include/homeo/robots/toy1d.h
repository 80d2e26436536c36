#pragma once
// The one-dimensional toy sensorimotor loop of thesis Sec 3.2.4: x_{t+1} = α y_t + ζ_t,
// ζ uniform in (−noise, noise). No physics engine.

#include "homeo/core/rng.h"
#include "homeo/robots/world.h"

namespace homeo::robots {

struct Toy1dParams {
  double alpha = 1.0;
  double noise = 0.02;
  double x0 = 0.0;

  /// Its fields as spec keys: name, range, unit and meaning, for the schema, the binding of a
  /// trial's values and docs/spec.md (the archive is homeo::engine::FieldCollector or FieldBinder).
  template <class V>
  void Visit(V& v) {
    v.Real("alpha", alpha, -10, 10, "", "hardware constant α of x_{t+1} = α·y_t + ζ_t");
    v.Real("noise", noise, 0, 1, "", "amplitude of the uniform noise ζ ∈ (−noise, noise)");
    v.Real("x0", x0, -10, 10, "", "initial sensor value x_0");
  }
};

class Toy1dWorld final : public World {
 public:
  Toy1dWorld(const Toy1dParams& p, Rng& rng) : p_(p), rng_(rng), x_(p.x0) {}
  int SensorCount() const override { return 1; }
  int MotorCount() const override { return 1; }
  void Sense(Eigen::VectorXd& x) override { x[0] = x_; }
  void Act(const Eigen::VectorXd& y) override;
  std::vector<StateGroup> StateGroups() const override { return {}; }
  void State(Eigen::VectorXd&) const override {}
  std::optional<WorldFault> Check() const override;

 private:
  Toy1dParams p_;
  Rng& rng_;
  double x_;
};

}  // namespace homeo::robots
