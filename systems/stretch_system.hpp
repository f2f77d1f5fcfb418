#pragma once
// Stretch (DESIGN 1.2): XPBD distance constraints over a range of the edge store.
#include <algorithm>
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

// max |L'/L - 1| over edges [begin, end) that are inextensible and have a free end: what the
// adaptive substeps watch (World::step).
inline float maxStrainOf(const EdgeStore& es, const ParticleStore& ps, size_t begin, size_t end) {
  float worst = 0;
  for (size_t e = begin; e < end; ++e) {
    const auto [a, b] = es.particles[e];
    if ((es.compliant() && es.compliance[e] > 0) || ps.predicted[a][3] + ps.predicted[b][3] == 0) continue;
    worst = std::max(worst, std::abs((ps.position[a] - ps.position[b]).norm() / es.restLength[e] - 1.0f));
  }
  return worst;
}

// The same sweep eight constraints at a time with AVX2, bit-identical to solveStretch.
// Only call where cpuHasAvx2() (systems/simd.hpp).
void solveStretchAvx2(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2);

}  // namespace crease
