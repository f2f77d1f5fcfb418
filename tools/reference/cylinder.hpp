#pragma once
// Reference: a plate of bending stiffness B rolled isometrically onto a cylinder of radius R
// stores B/2 * A / R^2, whatever the direction it is bent in. measureRolledEnergy rolls a
// grid sheet onto a cylinder whose bend direction makes angle `angle` (radians) with x, and
// returns the model's bending energy per area of the interior stencils (those with no vertex
// on the sheet's edge, each owning a third of its two triangles), divided by B/2 / R^2: 1 is
// exact, and its spread over angles is the mesh's anisotropy. Used by the calibration test
// and by tools/anisotropy (docs/accuracy.md's chart).
#include <cmath>
#include <stdexcept>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "systems/bending_kernel.hpp"

namespace crease::reference {

inline double rolledEnergyRatio(GridPattern pattern, double R, double angle, int resolution = 21) {
  const float size = 0.1f;
  GridDesc d;
  d.pattern = pattern;
  d.sizeX = size;
  d.resolutionX = d.resolutionZ = resolution;
  d.sizeZ = size;
  if (pattern == GridPattern::kEquilateral) {  // rows sqrt(3)/2 apart: equilateral triangles
    d.resolutionZ = resolution + 2;
    d.sizeZ = size * std::sqrt(3.0f) / 2.0f * float(d.resolutionZ - 1) / float(d.resolutionX - 1);
  }
  GridMesh m;
  if (!makeGrid(d, &m).ok()) throw std::runtime_error("rolledEnergyRatio: bad grid");
  const double B = 3e-4;
  SheetDesc s;
  s.positions = m.positions;
  s.triangles = m.triangles;
  s.material.bendingStiffness = float(B);
  World w;
  SheetId id;
  if (!w.addSheet(s, &id).ok()) throw std::runtime_error("rolledEnergyRatio: sheet refused");
  const WorldState& st = stateOf(w);
  auto onEdge = [&](uint32_t i) {
    const Vec3f& p = st.particles.rest[i];
    return p.x() <= 1e-6f || p.x() >= size - 1e-6f || p.z() <= 1e-6f || p.z() >= d.sizeZ - 1e-6f;
  };
  // Bend along `direction`, about an axis through the sheet's centre along `axis`.
  const Vec3d direction(std::cos(angle), 0, std::sin(angle)), axis(-std::sin(angle), 0, std::cos(angle));
  const Vec3d centre(0.5 * size, 0, 0.5 * double(d.sizeZ));
  std::vector<Vec3d> x(st.particles.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const Vec3d r = st.particles.rest[i].cast<double>() - centre;
    const double a = r.dot(direction) / R;  // arc length along the bend becomes angle * R
    x[i] = r.dot(axis) * axis + R * std::sin(a) * direction + Vec3d(0, R * (1 - std::cos(a)), 0);
  }
  double energy = 0, area = 0;
  for (size_t k = 0; k < st.stencils.size(); ++k) {
    const auto& q = st.stencils.particles[k];
    if (onEdge(q[0]) || onEdge(q[1]) || onEdge(q[2]) || onEdge(q[3])) continue;
    const auto& K = st.stencils.K[k];
    const Vec3d v = bendingVector<double>({double(K[0]), double(K[1]), double(K[2]), double(K[3])}, x[q[0]], x[q[1]],
                                          x[q[2]], x[q[3]]);
    energy += v.squaredNorm() / (2.0 * double(st.stencils.compliance[k]));
    area += double(st.stencils.compliance[k]) * B / 3.0;  // alpha_b = (A0 + A1) / B
  }
  return energy / area / (B / 2.0 / (R * R));
}

}  // namespace crease::reference
