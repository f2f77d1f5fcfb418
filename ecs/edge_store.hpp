#pragma once
// Stretch constraints (one per mesh edge), structure of arrays.
#include <array>
#include <vector>

#include "ecs/vec.hpp"

namespace crease {

struct EdgeStore {
  std::vector<std::array<uint32_t, 2>> particles;  // global particle indices (a, b)
  std::vector<float> restLength;                   // L, m
  std::vector<float> compliance;                   // alpha, m/N (0 = inextensible)
  std::vector<float> lambda;                       // XPBD multiplier, N s^2

  size_t size() const { return particles.size(); }
  void reserve(size_t n) {
    particles.reserve(n);
    restLength.reserve(n);
    compliance.reserve(n);
    lambda.reserve(n);
  }
};

}  // namespace crease
