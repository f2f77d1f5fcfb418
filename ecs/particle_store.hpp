#pragma once
// Per-particle components, one contiguous array per field (structure of arrays).
#include <vector>

#include "ecs/vec.hpp"

namespace crease {

struct ParticleStore {
  std::vector<Vec3f> position;   // x, m
  std::vector<Vec3f> predicted;  // p, m: the solver's working positions within a substep
  std::vector<Vec3f> velocity;   // v, m/s
  std::vector<float> inverseMass;  // w, 1/kg; 0 = not moved by the solver (pinned or driven)
  std::vector<Vec3f> rest;       // rest position, m (for max_drop_m and handle targets)

  size_t size() const { return position.size(); }
  void resize(size_t n) {
    position.resize(n);
    predicted.resize(n);
    velocity.resize(n);
    inverseMass.resize(n);
    rest.resize(n);
  }
};

}  // namespace crease
