#pragma once
// Stretch constraints (one per mesh edge), structure of arrays.
#include <array>
#include <vector>

#include "ecs/field.hpp"
#include "ecs/vec.hpp"

namespace crease {

struct EdgeStore {
  std::vector<std::array<uint32_t, 2>> particles;  // global particle indices (a, b)
  std::vector<float> restLength;                   // L, m
  // Only when some edge is compliant: an inextensible edge (alpha = 0) never reads its
  // multiplier (alpha~ lambda = 0), so inextensible sheets store neither.
  std::vector<float> compliance;                   // alpha, m/N
  std::vector<float> lambda;                       // XPBD multiplier, N s^2

  // f(kind, s.field...) for every field, the same field of each store given (ecs/field.hpp).
  template <class F, class... S>
  static void forEachField(F&& f, S&... s) {
    f(Field::kStructure, s.particles...), f(Field::kStructure, s.restLength...);
    f(Field::kStructure, s.compliance...), f(Field::kStructure, s.lambda...);
  }

  bool compliant() const { return !compliance.empty(); }

  size_t size() const { return particles.size(); }
};

}  // namespace crease
