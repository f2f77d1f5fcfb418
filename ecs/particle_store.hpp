#pragma once
// Per-particle components, one contiguous array per field (structure of arrays).
// The solver's hot state is `predicted`: position and inverse mass packed in one aligned
// float4, so a constraint reads everything it needs of a particle in one 16-byte load.
#include <vector>

#include "ecs/vec.hpp"

namespace crease {

struct ParticleStore {
  std::vector<Vec4f> predicted;  // (p, w): predicted position, m; inverse mass, 1/kg (0 = not moved by the solver)
  std::vector<Vec3f> position;   // x, m
  std::vector<Vec3f> velocity;   // v, m/s
  std::vector<Vec3f> rest;       // rest position, m (for max_drop_m and handle targets)

  size_t size() const { return position.size(); }
  void resize(size_t n) {
    predicted.resize(n);
    position.resize(n);
    velocity.resize(n);
    rest.resize(n);
  }
  float inverseMass(size_t i) const { return predicted[i][3]; }
  void setInverseMass(size_t i, float w) { predicted[i][3] = w; }
  auto p(size_t i) { return predicted[i].head<3>(); }
  auto p(size_t i) const { return predicted[i].head<3>(); }
};

}  // namespace crease
