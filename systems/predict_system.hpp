#pragma once
// Predict (DESIGN 1.1 step 2): v += h g, p = x + h v for particles with w > 0.
// Particles with w = 0 keep p as set: equal to x when pinned, the target when driven.
#include "ecs/particle_store.hpp"

namespace crease {

inline void predictParticles(ParticleStore& ps, size_t begin, size_t end, const Vec3f& gravity, float h) {
  for (size_t i = begin; i < end; ++i) {
    if (ps.inverseMass(i) == 0.0f) continue;
    ps.velocity[i] += h * gravity;
    ps.p(i) = ps.position[i] + h * ps.velocity[i];
  }
}

}  // namespace crease
