#pragma once
// Stretch (DESIGN 1.2): XPBD distance constraints over a range of the edge store.
#include "ecs/edge_store.hpp"
#include "ecs/particle_store.hpp"
#include "systems/distance_kernel.hpp"

namespace crease {

inline void solveStretch(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec3f* p = ps.predicted.data();
  const float* w = ps.inverseMass.data();
  for (size_t e = begin; e < end; ++e) {
    const auto [a, b] = es.particles[e];
    es.lambda[e] += projectDistance<float>(p[a], p[b], w[a], w[b], es.restLength[e], es.compliance[e] * invH2,
                                           es.lambda[e]);
  }
}

}  // namespace crease
