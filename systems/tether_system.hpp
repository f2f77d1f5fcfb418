#pragma once
// Long-range attachments (Kim, Chentanez, Mueller 2012, "Long range attachments - a
// method to simulate inextensible clothing in computer games"). Gauss-Seidel carries
// tension across a sheet one constraint at a time, so a sheet hung from a few pins
// stretches near them (the classic PBD stretchiness). An inextensible sheet can never
// put a particle farther from a pin than its rest distance, so each free particle is
// tied to its nearest pins by the unilateral constraint |p - a| <= L, projected onto the
// free particle alone (the pin has w = 0). Rest distances are the ways along the rest sheet
// (straight lines where it is flat and convex). Where the way turns round a corner of the
// outline (an L's inner corner, a hole's), the tie to the pin lets the far side swing round
// the corner until the straight line is that long; so such a particle is also tied to the
// corner, |p - c| <= L, a constraint between two free particles, projected on both by their
// masses (moving only p would drag it after a moving corner with force the corner never feels,
// and add energy: measured on the L shape).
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

// A sheet to tether: its particles [begin, end) and its triangles (indices from begin).
struct TetherSheet {
  uint32_t begin = 0, end = 0;
  std::span<const std::array<uint32_t, 3>> triangles;
};

// Ties every free particle of each sheet to its two nearest pinned particles of the same
// connected piece (a pin on another piece does not hold it), and, on a flat sheet, to the
// last free corner its way to the nearest pin turns at. The rest distance must never be
// shorter than the distance along the sheet, or the tether would stretch the sheet itself:
// - a flat rest sheet whose outline is convex (one boundary loop, every boundary vertex on
//   the inner side of every boundary edge) takes straight lines, the exact distance; its pins
//   are subsampled to at most kMaxAnchors candidates so building stays O(n);
// - any other sheet (holes, notches, curved or several pieces) takes shortest paths over its
//   edges and across each hinge (the straight line between the two wings in the unfolded
//   pair of triangles), found by a Dijkstra search from every pin at once that keeps the two
//   nearest pins per particle. A path on the sheet is never shorter than the geodesic. On a
//   flat sheet, paths also run straight wherever the line stays on the sheet (any-angle
//   search), so they turn mostly at the outline's corners: at the geodesic on an L, up to
//   about 5% longer around holes. On a
//   curved one they keep to edges and hinges: on a regular grid at most 8.2% longer (the
//   widest gap between the directions those offer is 45 degrees), so its tethers are that
//   much looser.
void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned, std::span<const TetherSheet> sheets,
                  TetherStore& out);

}  // namespace crease
