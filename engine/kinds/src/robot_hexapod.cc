// robot.kind = "hexapod": the 12-DoF six-legged walker (thesis Secs 3.2.5.2, 5.5.2.2).

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "homeo/kinds/registry.h"
#include "homeo/robots/hexapod.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

/// leg_coordination: the mean over the 15 pairs of legs of |ρ|, the correlation of their
/// front/back hip sensors (x_{2l+1}) over the steps after warm-up. Legs that swing in fixed phase
/// relations (a gait, in phase or in antiphase) give values near 1, independent legs near 0.
class LegCoordination final : public MetricGroup {
 public:
  void Add(const Eigen::VectorXd& x, const Eigen::VectorXd&) override {
    for (int i = 0; i < kLegs; ++i) {
      const double xi = x[2 * i + 1];
      sum_[i] += xi;
      for (int j = i; j < kLegs; ++j) prod_[i][j] += xi * x[2 * j + 1];
    }
    ++n_;
  }
  void Values(std::vector<double>& out) const override {
    if (n_ < 2) {
      out.push_back(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    const double n = static_cast<double>(n_);
    auto cov = [&](int i, int j) { return prod_[i][j] / n - (sum_[i] / n) * (sum_[j] / n); };
    double total = 0;
    int pairs = 0;
    for (int i = 0; i < kLegs; ++i)
      for (int j = i + 1; j < kLegs; ++j) {
        const double d = std::sqrt(cov(i, i) * cov(j, j));
        total += d > 0 ? std::abs(cov(i, j)) / d : 0.0;
        ++pairs;
      }
    out.push_back(total / pairs);
  }

 private:
  static constexpr int kLegs = 6;
  double sum_[kLegs] = {};
  double prod_[kLegs][kLegs] = {};
  std::int64_t n_ = 0;
};

class Hexapod final : public ArenaRobotConfig<robots::HexapodParams, robots::HexapodWorld> {
 public:
  using ArenaRobotConfig::ArenaRobotConfig;
  std::vector<MetricDef> Metrics() const override {
    return {PlanarMetrics(*Coverage()),
            // the mean signed speed along the trunk's forward axis (the Ch. 5 reward)
            MeanOfState("sagittal_speed", "world/velocity", "v_forward", false),
            // the mean height of the trunk centre above z = 0 (does it prop itself up? docs/robots.md "Hexapod")
            MeanOfState("trunk_height", "pose", "z", false),
            {{"leg_coordination"}, [](const StateLayout&) { return std::make_unique<LegCoordination>(); }}};
  }
};

}  // namespace

RobotKind HexapodRobotKind() {
  auto k = MakeKind<RobotKind, Hexapod>("robot", "hexapod", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = ArenaPathPlot("hexapod");
  return k;
}

}  // namespace homeo::engine::kinds
