#pragma once
// Long-range attachments (unilateral tethers to pinned particles), structure of arrays.
// Tethers are grouped in slots: slot k holds every particle's k-th tether, so no two
// tethers of one slot move the same particle.
#include <cstdint>
#include <vector>

namespace crease {

struct TetherStore {
  std::vector<uint32_t> particle;  // the free particle, global index
  std::vector<uint32_t> anchor;    // the pinned particle it is tied to
  std::vector<float> length;       // rest distance, m: the tether allows no more
  std::vector<uint32_t> slotStart; // slot s is [slotStart[s], slotStart[s+1])

  size_t size() const { return particle.size(); }
  void clear() {
    particle.clear();
    anchor.clear();
    length.clear();
    slotStart.assign(1, 0);
  }
};

}  // namespace crease
