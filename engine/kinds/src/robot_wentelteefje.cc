// robot.kind = "wentelteefje": the curl-up creature, 12 spine DoF and six legs (thesis Secs 3.2.5.2,
// 5.3).

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "homeo/kinds/registry.h"
#include "homeo/robots/wentelteefje.h"
#include "mobile.h"

namespace homeo::engine::kinds {
namespace {

/// curl_ups: the whole turns of the body's roll over the steps after warm-up, floor(max − min) of
/// the "world/roll" turns (the first trunk segment's accumulated rotation about its lateral axis):
/// rolling three turns forward gives 3, a back-and-forth rocking or a half flip 0.
class CurlUps final : public MetricGroup {
 public:
  explicit CurlUps(Eigen::Index turns) : turns_(turns) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    lo_ = std::min(lo_, s[turns_]);
    hi_ = std::max(hi_, s[turns_]);
  }
  void Values(std::vector<double>& out) const override { out.push_back(hi_ >= lo_ ? std::floor(hi_ - lo_) : 0.0); }

 private:
  Eigen::Index turns_;
  double lo_ = std::numeric_limits<double>::infinity();
  double hi_ = -std::numeric_limits<double>::infinity();
};

class Wentelteefje final : public ArenaRobotConfig<robots::WentelteefjeParams, robots::WentelteefjeWorld> {
 public:
  using ArenaRobotConfig::ArenaRobotConfig;
  std::vector<MetricDef> Metrics() const override {
    return {PlanarMetrics(*Coverage()),
            // the mean horizontal speed of the centre of mass (the Sec 5.3 reward is its absolute velocity)
            MeanOfState("com_speed", "world/com", "speed", false),
            {{"curl_ups"},
             [](const StateLayout& l) { return std::make_unique<CurlUps>(l.Column("world/roll", "turns")); }}};
  }
};

}  // namespace

RobotKind WentelteefjeRobotKind() {
  auto k = MakeKind<RobotKind, Wentelteefje>("robot", "wentelteefje", [](auto& v, auto& p) { p.Visit(v); });
  k.plot = ArenaPathPlot("wentelteefje");
  return k;
}

}  // namespace homeo::engine::kinds
