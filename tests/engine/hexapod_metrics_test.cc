// The hexapod's leg_coordination metric (docs/schema.md) on known signals: legs in fixed phase
// relations give 1, independent legs about 0.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/kinds/registry.h"

using namespace homeo;
using namespace homeo::engine;

namespace {

// The value of `name` after feeding the hexapod kind's metric group the sensor vectors `xs`.
double Fed(const std::string& name, const std::vector<Eigen::VectorXd>& xs) {
  const auto kind = FindRobotKind("hexapod");
  const auto cfg = kind->bind(ParamSet{});
  for (const auto& def : cfg->Metrics())
    for (std::size_t i = 0; i < def.names.size(); ++i)
      if (def.names[i] == name) {
        auto group = def.make(StateLayout({}));
        const Eigen::VectorXd state;
        for (const auto& x : xs) group->Add(x, state);
        std::vector<double> out;
        group->Values(out);
        return out.at(i);
      }
  ADD_FAILURE() << "no metric " << name;
  return 0;
}

}  // namespace

TEST(HexapodMetrics, LegCoordinationIsOneForFixedPhaseRelationsAndNearZeroForIndependentLegs) {
  std::vector<Eigen::VectorXd> tripod, independent;
  Rng rng(5);
  for (int t = 0; t < 20000; ++t) {
    Eigen::VectorXd x(12), r(12);
    for (int l = 0; l < 6; ++l) {
      x[2 * l] = rng.Uniform(-1, 1);                                    // up/down: not part of the measure
      x[2 * l + 1] = (l % 2 == 0 ? 1 : -1) * 0.8 * std::sin(0.05 * t);  // a tripod: two groups in antiphase
      r[2 * l] = rng.Uniform(-1, 1);
      r[2 * l + 1] = rng.Uniform(-1, 1);
    }
    tripod.push_back(x);
    independent.push_back(r);
  }
  EXPECT_NEAR(Fed("leg_coordination", tripod), 1.0, 1e-9);
  EXPECT_LT(Fed("leg_coordination", independent), 0.03);
  EXPECT_TRUE(std::isnan(Fed("leg_coordination", {})));
}
