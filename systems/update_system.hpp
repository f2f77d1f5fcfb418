#pragma once
// Update (DESIGN 1.1 step 5): v = (p - x) / h, damping on v, x = p.
// Damping is applied as v /= (1 + damping h): unconditionally stable for any rate and step.
#include "ecs/particle_store.hpp"

namespace crease {

inline void updateParticles(ParticleStore& ps, size_t begin, size_t end, float h, float damping) {
  const float invH = 1.0f / h;
  const float damp = 1.0f / (1.0f + damping * h);
  for (size_t i = begin; i < end; ++i) {
    const Vec3f p = ps.p(i);
    Vec3f v = (p - ps.position[i]) * invH;
    if (ps.inverseMass(i) != 0.0f) v *= damp;
    ps.velocity[i] = v;
    ps.position[i] = p;
  }
}

}  // namespace crease
