#pragma once
// Long-range attachments (unilateral tethers to pinned particles), structure of arrays:
// one record per free particle with its two anchors, so no two records move the same
// particle and a sweep over them needs no colouring.
#include <array>
#include <cstdint>
#include <vector>

namespace crease {

struct TetherStore {
  std::vector<uint32_t> particle;               // the free particle, global index
  std::vector<std::array<uint32_t, 2>> anchor;  // the pinned particles it is tied to (equal if one)
  std::vector<std::array<float, 2>> length;     // rest distances, m: the tethers allow no more

  size_t size() const { return particle.size(); }
  void clear() {
    particle.clear();
    anchor.clear();
    length.clear();
  }
};

}  // namespace crease
