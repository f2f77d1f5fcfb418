#pragma once
// Per-particle components, one contiguous array per field (structure of arrays).
// The solver's hot state is `predicted`: position and inverse mass packed in one aligned
// float4, so a constraint reads everything it needs of a particle in one 16-byte load.
#include <vector>

#include "ecs/field.hpp"
#include "ecs/vec.hpp"

namespace crease {

struct ParticleStore {
  std::vector<Vec4f> predicted;  // (p, w): predicted position, m; inverse mass, 1/kg (0 = not moved by the solver)
  std::vector<Vec3f> position;   // x, m
  std::vector<Vec3f> velocity;   // v, m/s
  std::vector<Vec3f> rest;       // rest position, m (for max_drop_m and handle targets)

  // f(kind, s.field...) for every field, the same field of each store given (ecs/field.hpp).
  template <class F, class... S>
  static void forEachField(F&& f, S&... s) {
    f(Field::kState, s.predicted...), f(Field::kState, s.position...), f(Field::kState, s.velocity...);
    f(Field::kStructure, s.rest...);
  }

  size_t size() const { return position.size(); }
  void resize(size_t n) {
    forEachField([n](Field, auto& field) { field.resize(n); }, *this);
  }
  float inverseMass(size_t i) const { return predicted[i][3]; }
  void setInverseMass(size_t i, float w) { predicted[i][3] = w; }
  auto p(size_t i) { return predicted[i].head<3>(); }
  auto p(size_t i) const { return predicted[i].head<3>(); }
};

}  // namespace crease
