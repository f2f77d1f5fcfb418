#pragma once
// Long-range attachments (Kim, Chentanez, Mueller 2012). Gauss-Seidel carries tension across
// a sheet one constraint at a time, so a sheet hung from a few pins stretches near them. An
// inextensible sheet never puts a particle farther from a pin than its rest distance along the
// sheet, so each free particle is tied to its nearest pins by |p - a| <= L, moving p alone.
// Where the way turns round a corner of the outline, the far side could swing round it, so
// such a particle is also tied to the corner, |p - c| <= L, moving both by their masses
// (moving p alone would drag it after the corner with a force the corner never feels).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "ecs/particle_store.hpp"
#include "ecs/tether_store.hpp"
#include "systems/distance_kernel.hpp"

namespace crease {

// The point of the two balls |p - a_k| <= L_k nearest to p. Projecting onto one ball after
// the other converges slowly where the balls barely overlap, which is exactly the top edge of
// a sheet hung from two corners (its middle is as far from both as it may be): alternating
// projections there left it sagging 13 mm at 256 x 256. The nearest point is exact: inside
// both, on one sphere inside the other ball, or on the circle where the spheres meet.
inline Vec3f nearestInTwoBalls(Vec3f p, Vec3f a0, float l0, Vec3f a1, float l1) {
  const auto onto = [&](Vec3f a, float l) {
    const Vec3f d = p - a;
    const float len2 = d.squaredNorm();
    return len2 <= l * l ? p : Vec3f(a + d * (l / std::sqrt(len2)));
  };
  const Vec3f q0 = onto(a0, l0);
  if ((q0 - a1).squaredNorm() <= l1 * l1) return q0;
  const Vec3f q1 = onto(a1, l1);
  if ((q1 - a0).squaredNorm() <= l0 * l0) return q1;
  const Vec3f axis = a1 - a0;
  const float dist = axis.norm();
  if (!(dist > 0)) return (q0 - a0).squaredNorm() < (q1 - a0).squaredNorm() ? q0 : q1;  // one anchor
  const Vec3f u = axis / dist;
  // The circle: centre a0 + t u, radius r, in the plane normal to u (t clamped so the balls,
  // which always overlap on the rest sheet, give a point even when round-off parts them).
  const float t = std::clamp((dist * dist + l0 * l0 - l1 * l1) / (2 * dist), -l0, l0);
  const Vec3f centre = a0 + u * t;
  const float r = std::sqrt(std::max(l0 * l0 - t * t, 0.0f));
  const Vec3f off = (p - centre) - u * (p - centre).dot(u);
  const float offLen = off.norm();
  return offLen > 0 ? Vec3f(centre + off * (r / offLen)) : centre;
}

inline void solveTethers(const TetherStore& ts, ParticleStore& ps, size_t begin, size_t end) {
  for (size_t t = begin; t < end; ++t) {
    const uint32_t i = ts.particle[t];
    if (ps.inverseMass(i) == 0.0f) continue;  // driven by a handle now
    const auto [a0, a1] = ts.anchor[t];
    const auto [l0, l1] = ts.length[t];
    ps.p(i) = nearestInTwoBalls(ps.p(i), ps.p(a0), l0, ps.p(a1), l1);
  }
}

// Ties to one corner, in turn: group [begin, end) of the store.
inline void solveCornerTies(const TetherStore& ts, ParticleStore& ps, size_t begin, size_t end) {
  for (size_t t = begin; t < end; ++t) {
    const uint32_t i = ts.particle[t], c = ts.anchor[t][0];
    const float limit = ts.length[t][0];
    if ((ps.p(i) - ps.p(c)).squaredNorm() <= limit * limit) continue;  // slack: a tie never pushes
    projectDistance(ps.p(i).data(), ps.p(c).data(), ps.inverseMass(i), ps.inverseMass(c), limit, 0.0f, 0.0f);
  }
}

// What tethering needs of a sheet's rest shape, whatever its pins: found on its first bake
// and kept, so new pins cost only the way to them.
struct TetherShape {
  bool analysed = false;
  bool flat = false, convex = false;  // convex: a flat sheet whose outline is (straight lines)
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // of a flat sheet
  std::vector<std::array<uint32_t, 4>> halfEdges;    // sorted (see tether_system.cpp); not if convex
};

// A sheet to tether: its particles [begin, end), its triangles (indices from begin) and the
// cache of its shape.
struct TetherSheet {
  uint32_t begin = 0, end = 0;
  std::span<const std::array<uint32_t, 3>> triangles;
  TetherShape* shape = nullptr;
};

// Ties every free particle of each sheet to its two nearest pins on the same connected piece
// and, on a flat sheet, to the last free corner its way to the nearest pin turns at. Rest
// distances are never shorter than the way along the sheet, or a tether would stretch it:
// straight lines on a flat convex sheet (pins subsampled to kMaxAnchors); otherwise shortest
// paths over edges and across hinges (Dijkstra from every pin at once), straightened by line
// of sight on a flat sheet (at the geodesic on an L). On a curved sheet paths keep to edges
// and hinges: up to 8.2% longer on a regular grid, so its tethers are that much looser.
void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned, std::span<const TetherSheet> sheets,
                  TetherStore& out);

}  // namespace crease
