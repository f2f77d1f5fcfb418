#pragma once
// Bending (DESIGN 1.3): Bergou's isometric model as the linear vector constraint
// C = v(x) - r with r = 0 (flat rest state), over a range of the stencil store.
#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"
#include "systems/bending_kernel.hpp"

namespace crease {

inline void solveBending(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec3f* p = ps.predicted.data();
  const float* w = ps.inverseMass.data();
  const Vec3f zero = Vec3f::Zero();
  for (size_t s = begin; s < end; ++s) {
    const auto [i0, i1, i2, i3] = ss.particles[s];
    ss.lambda[s] += projectBending<float>(p[i0], p[i1], p[i2], p[i3], ss.K[s], {w[i0], w[i1], w[i2], w[i3]}, zero,
                                          ss.compliance[s] * invH2, ss.lambda[s]);
  }
}

}  // namespace crease
