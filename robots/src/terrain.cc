#include "terrain.h"

#include <cmath>
#include <numbers>
#include <vector>

namespace homeo::robots::detail {
namespace {
constexpr double kHeightfieldStep = 0.25;  // m between terrain samples
/// Floor and walls are plastic. Static storage: it outlives every world its geoms are in.
constexpr Material kGround = kPlastic;
}  // namespace

Terrain::Terrain(OdeWorld& world, const TerrainParams& p) : p_(p) {
  dSpaceID space = world.space();
  const int samples = static_cast<int>(std::lround(p_.arena_size / kHeightfieldStep)) + 1;
  std::vector<double> heights(static_cast<std::size_t>(samples) * samples);
  double hmax = 0.0;
  for (int j = 0; j < samples; ++j)
    for (int i = 0; i < samples; ++i) {
      const double x = -p_.arena_size / 2 + i * p_.arena_size / (samples - 1);
      const double y = p_.arena_size / 2 - j * p_.arena_size / (samples - 1);  // local z = −world y
      const double h = Height(x, y);
      heights[static_cast<std::size_t>(j) * samples + i] = h;
      hmax = std::max(hmax, h);
    }
  dHeightfieldDataID data = world.Own(dGeomHeightfieldDataCreate());
  dGeomHeightfieldDataBuildDouble(data, heights.data(), 1, p_.arena_size, p_.arena_size, samples, samples, 1.0, 0.0,
                                  1.0, 0);
  dGeomHeightfieldDataSetBounds(data, 0.0, hmax);
  dGeomID hf = world.Own(dCreateHeightfield(space, data, 1));
  dMatrix3 r;
  dRFromAxisAndAngle(r, 1, 0, 0, std::numbers::pi / 2);  // heightfield's local y becomes world z
  dGeomSetRotation(hf, r);
  OdeWorld::SetMaterial(hf, &kGround);
  const double half = p_.arena_size / 2, t = 0.5, hw = 1.0 + hmax;
  const double walls[4][5] = {{half + t / 2, 0, t, p_.arena_size + 2 * t, hw},
                              {-half - t / 2, 0, t, p_.arena_size + 2 * t, hw},
                              {0, half + t / 2, p_.arena_size + 2 * t, t, hw},
                              {0, -half - t / 2, p_.arena_size + 2 * t, t, hw}};
  for (const auto& wl : walls) {
    dGeomID g = world.Own(dCreateBox(space, wl[2], wl[3], wl[4]));
    dGeomSetPosition(g, wl[0], wl[1], wl[4] / 2);
    OdeWorld::SetMaterial(g, &kGround);
  }
}

bool Terrain::Inside(double x, double y, double margin) const {
  const double half = p_.arena_size / 2 + margin;
  return std::abs(x) <= half && std::abs(y) <= half;
}

}  // namespace homeo::robots::detail
