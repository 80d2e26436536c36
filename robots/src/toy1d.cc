#include "homeo/robots/toy1d.h"

#include <cmath>

namespace homeo::robots {

void Toy1dWorld::Act(const Eigen::VectorXd& y) {
  x_ = p_.alpha * y[0] + rng_.Uniform(-p_.noise, p_.noise);  // thesis Sec 3.2.4
}

std::optional<WorldFault> Toy1dWorld::Check() const {
  if (!std::isfinite(x_)) return WorldFault{"sensor x is not finite"};
  return std::nullopt;
}

}  // namespace homeo::robots
