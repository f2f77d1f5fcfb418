#pragma once
// Stretch constraints (one per mesh edge), structure of arrays.
#include <array>
#include <vector>

#include "ecs/vec.hpp"

namespace crease {

struct EdgeStore {
  std::vector<std::array<uint32_t, 2>> particles;  // global particle indices (a, b)
  std::vector<float> restLength;                   // L, m
  // Only when some edge is compliant: an inextensible edge (alpha = 0) never reads its
  // multiplier (alpha~ lambda = 0), so inextensible sheets store neither.
  std::vector<float> compliance;                   // alpha, m/N
  std::vector<float> lambda;                       // XPBD multiplier, N s^2

  bool compliant() const { return !compliance.empty(); }

  size_t size() const { return particles.size(); }
};

}  // namespace crease
