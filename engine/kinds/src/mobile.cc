#include "mobile.h"

#include <cmath>

#include "homeo/robots/world.h"

namespace homeo::engine::kinds {
namespace {

class Planar final : public MetricGroup {
 public:
  Planar(const CoverageGrid& g, const StateLayout& layout)
      : grid_(-g.half, g.half, g.cells, -g.half, g.half, g.cells),
        x_(layout.Column("pose", "x")),
        y_(layout.Column("pose", "y")) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    grid_.Add(s[x_], s[y_]);
    path_.Add(s[x_], s[y_]);
    stuck_.Add(s[x_], s[y_]);
  }
  void Values(std::vector<double>& out) const override {
    out.push_back(100.0 * grid_.Fraction());
    out.push_back(path_.Value());
    const double t = static_cast<double>(std::max<std::int64_t>(path_.Samples() - 1, 1)) * robots::kControlPeriod;
    out.push_back(path_.Value() / t);
    out.push_back(stuck_.Value());
  }

 private:
  analysis::GridCoverage grid_;
  analysis::PathLength path_;
  analysis::StillShare stuck_{kStuckSpeed * robots::kControlPeriod};
  Eigen::Index x_, y_;
};

class MeanOf final : public MetricGroup {
 public:
  MeanOf(Eigen::Index column, bool abs) : column_(column), abs_(abs) {}
  void Add(const Eigen::VectorXd&, const Eigen::VectorXd& s) override {
    mean_.Add(abs_ ? std::abs(s[column_]) : s[column_]);
  }
  void Values(std::vector<double>& out) const override { out.push_back(mean_.Value()); }

 private:
  analysis::Mean mean_;
  Eigen::Index column_;
  bool abs_;
};

}  // namespace

MetricDef PlanarMetrics(const CoverageGrid& grid) {
  return {{"coverage", "path_length", "mean_speed", "stuck"},
          [grid](const StateLayout& l) { return std::make_unique<Planar>(grid, l); }};
}

MetricDef MeanOfState(const std::string& name, const std::string& dataset, const std::string& column, bool abs) {
  return {{name}, [=](const StateLayout& l) { return std::make_unique<MeanOf>(l.Column(dataset, column), abs); }};
}

}  // namespace homeo::engine::kinds
