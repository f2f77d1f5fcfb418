#pragma once
// Stretch (DESIGN 1.2): XPBD distance constraints over a range of the edge store.
#include <cmath>

#include "ecs/edge_store.hpp"
#include "ecs/particle_store.hpp"
#include "systems/distance_kernel.hpp"

namespace crease {

inline void solveStretch(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec4f* p = ps.predicted.data();
  if (!es.compliant()) {
    for (size_t e = begin; e < end; ++e) {
      const auto [a, b] = es.particles[e];
      projectDistance<float>(p[a].data(), p[b].data(), p[a][3], p[b][3], es.restLength[e], 0.0f, 0.0f);
    }
    return;
  }
  for (size_t e = begin; e < end; ++e) {
    const auto [a, b] = es.particles[e];
    es.lambda[e] += projectDistance<float>(p[a].data(), p[b].data(), p[a][3], p[b][3], es.restLength[e],
                                           es.compliance[e] * invH2, es.lambda[e]);
  }
}

// Whether edge e has a free end and the solve holds it rigid: inextensible, or any edge with
// `rigid` (plain PBD solves them all so). The strain cap watches these.
inline bool heldRigid(const EdgeStore& es, const ParticleStore& ps, size_t e, bool rigid) {
  const auto [a, b] = es.particles[e];
  return (rigid || !es.compliant() || es.compliance[e] == 0) && ps.predicted[a][3] + ps.predicted[b][3] != 0;
}

// The strain cap (SolverSettings::strainCap) on edge e, if heldRigid picks it: a length outside
// [(1 - cap) L, (1 + cap) L] by more than kStrainCapSlack of it is projected, hard, to the
// nearer bound. Returns how far outside it was (m): 0 if left alone. (Projected to its bound,
// an edge lands within rounding of it; counted again, it would keep the passes going to their
// budget.)
inline constexpr float kStrainCapSlack = 1e-4f;
inline float capEdge(const EdgeStore& es, ParticleStore& ps, size_t e, float cap, bool rigid) {
  if (!heldRigid(es, ps, e, rigid)) return 0;
  Vec4f* p = ps.predicted.data();
  const auto [a, b] = es.particles[e];
  const float longest = (1 + cap) * es.restLength[e], shortest = (1 - cap) * es.restLength[e];
  const float length = (p[a].head<3>() - p[b].head<3>()).norm();
  const float bound = length > longest * (1 + kStrainCapSlack)   ? longest
                      : length < shortest * (1 - kStrainCapSlack) ? shortest
                                                                   : length;
  // Coincident ends give no direction to push along (projectDistance leaves them).
  if (bound == length || !(length > 1e-12f)) return 0;
  projectDistance<float>(p[a].data(), p[b].data(), p[a][3], p[b][3], bound, 0.0f, 0.0f);
  return std::abs(length - bound);
}

// The same sweep eight constraints at a time with AVX2, bit-identical to solveStretch.
// Only call where cpuHasAvx2() (systems/simd.hpp).
void solveStretchAvx2(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2);

}  // namespace crease
