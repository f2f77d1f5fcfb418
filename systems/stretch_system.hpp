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

// One pass of the strain cap (SolverSettings::strainCap) over the edges the solve holds
// rigid (as maxStrainOf picks them) with a free end, backwards when `reverse`: an edge whose
// length is outside [(1 - cap) L, (1 + cap) L] is projected, hard, to the nearer bound.
// Returns how far outside they were, summed (m): 0 if none.
inline float capStrain(EdgeStore& es, ParticleStore& ps, float cap, bool rigid, bool reverse) {
  Vec4f* p = ps.predicted.data();
  const bool skipCompliant = !rigid && es.compliant();
  float excess = 0;
  const size_t n = es.size();
  for (size_t k = 0; k < n; ++k) {
    const size_t e = reverse ? n - 1 - k : k;
    if (skipCompliant && es.compliance[e] > 0) continue;
    const auto [a, b] = es.particles[e];
    const float longest = (1 + cap) * es.restLength[e], shortest = (1 - cap) * es.restLength[e];
    const float length2 = (p[a].head<3>() - p[b].head<3>()).squaredNorm();
    if ((length2 <= longest * longest && length2 >= shortest * shortest) || p[a][3] + p[b][3] == 0) continue;
    const float length = std::sqrt(length2), bound = length > longest ? longest : shortest;
    excess += std::abs(length - bound);
    projectDistance<float>(p[a].data(), p[b].data(), p[a][3], p[b][3], bound, 0.0f, 0.0f);
  }
  return excess;
}

// max |L'/L - 1| over edges [begin, end) with a free end that the solve holds rigid (the
// inextensible ones, or all with `rigid`, as plain PBD solves them): what adaptive substeps
// watch (World::step). A non-finite length gives NaN, which wins: a try that blew up is not
// taken for a calm one.
inline float maxStrainOf(const EdgeStore& es, const ParticleStore& ps, size_t begin, size_t end, bool rigid) {
  float worst = 0;
  for (size_t e = begin; e < end; ++e) {
    const auto [a, b] = es.particles[e];
    if ((!rigid && es.compliant() && es.compliance[e] > 0) || ps.predicted[a][3] + ps.predicted[b][3] == 0) continue;
    const float strain = std::abs((ps.position[a] - ps.position[b]).norm() / es.restLength[e] - 1.0f);
    if (!(strain <= worst)) worst = strain;
  }
  return worst;
}

// The same sweep eight constraints at a time with AVX2, bit-identical to solveStretch.
// Only call where cpuHasAvx2() (systems/simd.hpp).
void solveStretchAvx2(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2);

}  // namespace crease
