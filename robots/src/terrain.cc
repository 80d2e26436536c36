#include "terrain.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace homeo::robots::detail {
namespace {
constexpr double kHeightfieldStep = 0.25;  // m between terrain samples
/// Walls and boxes are plastic, and so is the ground unless ground_hardness > 0. Static storage:
/// it outlives every world its geoms are in.
constexpr Material kGround = kPlastic;

/// The four walls around the floor, into `space`: inner faces at ±arena_size/2.
void BuildWalls(OdeWorld& world, dSpaceID space, const TerrainParams& p, double t, double hw) {
  const double half = p.arena_size / 2;
  const double walls[4][5] = {{half + t / 2, 0, t, p.arena_size + 2 * t, hw},
                              {-half - t / 2, 0, t, p.arena_size + 2 * t, hw},
                              {0, half + t / 2, p.arena_size + 2 * t, t, hw},
                              {0, -half - t / 2, p.arena_size + 2 * t, t, hw}};
  for (const auto& wl : walls) {
    dGeomID g = world.Own(dCreateBox(space, wl[2], wl[3], wl[4]));
    dGeomSetPosition(g, wl[0], wl[1], wl[4] / 2);
    OdeWorld::SetMaterial(g, &kGround);
  }
}

/// Box centres along one axis: the lattice nodes whose boxes lie wholly inside the walls.
std::vector<double> BoxCentres(const TerrainParams& p) {
  std::vector<double> out;
  const double half = p.arena_size / 2;
  const auto first = static_cast<long>(std::floor((-half - p.box_offset) / p.box_pitch));
  const auto last = static_cast<long>(std::ceil((half - p.box_offset) / p.box_pitch));
  for (long k = first; k <= last; ++k) {
    const double c = p.box_offset + static_cast<double>(k) * p.box_pitch;
    if (BoxInsideWalls(p, c)) out.push_back(c);
  }
  return out;
}
}  // namespace

Terrain::Terrain(OdeWorld& world, const TerrainParams& p)
    : p_(p), ground_(p.ground_hardness > 0 ? Rubber(p.ground_hardness) : kGround) {
  dSpaceID space = world.space();
  const Material* ground = p_.ground_hardness > 0 ? &ground_ : &kGround;
  const double t = p_.wall_thickness;
  if (p_.Boxes()) {
    if (p_.box_size >= p_.box_pitch)
      throw std::invalid_argument("terrain.box_size must be smaller than terrain.box_pitch (boxes would touch)");
    // The terrain's own space, nested in the world's (docs/robots.md#arena-and-terrain).
    dSpaceID terrain = dSimpleSpaceCreate(space);
    dSpaceSetCleanup(terrain, 0);  // its geoms are owned by the world
    world.Own(reinterpret_cast<dGeomID>(terrain));
    dGeomID plane = world.Own(dCreatePlane(terrain, 0, 0, 1, 0));
    OdeWorld::SetMaterial(plane, ground);
    const double h = p_.difficulty * p_.box_height;
    BuildWalls(world, terrain, p_, t, p_.wall_height > 0 ? p_.wall_height : 1.0 + h);
    if (h > 0) {
      const std::vector<double> centres = BoxCentres(p_);
      for (double cx : centres)
        for (double cy : centres) {
          dGeomID g = world.Own(dCreateBox(terrain, p_.box_size, p_.box_size, h));
          dGeomSetPosition(g, cx, cy, h / 2);
          OdeWorld::SetMaterial(g, &kGround);
        }
    }
    return;
  }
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
  OdeWorld::SetMaterial(hf, ground);
  BuildWalls(world, space, p_, t, p_.wall_height > 0 ? p_.wall_height : 1.0 + hmax);
}

bool Terrain::Inside(double x, double y, double margin) const {
  const double half = p_.arena_size / 2 + margin;
  return std::abs(x) <= half && std::abs(y) <= half;
}

void Terrain::CheckStart(double x, double y, double radius, const std::string& robot) const {
  if (!p_.Boxes() || p_.difficulty * p_.box_height <= 0) return;
  const double s = p_.box_size / 2;
  // The boxes near (x, y): the nearest lattice node and its neighbours along each axis.
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j) {
      const double cx = NearestBoxCentre(p_, x) + i * p_.box_pitch, cy = NearestBoxCentre(p_, y) + j * p_.box_pitch;
      if (!BoxInsideWalls(p_, cx) || !BoxInsideWalls(p_, cy)) continue;
      const double dx = std::max(0.0, std::abs(x - cx) - s), dy = std::max(0.0, std::abs(y - cy) - s);
      if (std::hypot(dx, dy) >= radius) continue;                                      // footprint off this box
      if (std::abs(x - cx) + radius <= s && std::abs(y - cy) + radius <= s) continue;  // wholly on top
      throw std::invalid_argument(robot + " start (" + std::to_string(x) + ", " + std::to_string(y) +
                                  ") lies partly on the terrain box at (" + std::to_string(cx) + ", " +
                                  std::to_string(cy) + "); start it in a channel between the boxes");
    }
}

}  // namespace homeo::robots::detail
