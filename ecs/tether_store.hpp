#pragma once
// Long-range attachments, structure of arrays. Records [0, pinTies) tie each free particle to
// its two nearest pins, one record per particle, so no two of them move the same particle and
// a sweep over them needs no colouring. The rest tie a particle to the free corner its way
// from the nearest pin turns at last (anchor[0] == anchor[1], both lengths equal), grouped by
// corner: group g is [groupStart[g], groupStart[g + 1]), and the groups of level k are
// [levelStart[k], levelStart[k + 1]). A particle has one corner tie at most, and a level's
// corners are tied themselves only to pins or at earlier levels, so a level's groups share no
// particle and run in parallel, each in turn.
#include <array>
#include <cstdint>
#include <vector>

namespace crease {

struct TetherStore {
  std::vector<uint32_t> particle;               // the tied particle, global index
  std::vector<std::array<uint32_t, 2>> anchor;  // the pins, or the corner twice
  std::vector<std::array<float, 2>> length;     // rest distances along the sheet, m: the ties allow no more
  uint32_t pinTies = 0;
  std::vector<uint32_t> groupStart{0};
  std::vector<uint32_t> levelStart{0};

  size_t size() const { return particle.size(); }
  void clear() {
    particle.clear();
    anchor.clear();
    length.clear();
    pinTies = 0;
    groupStart = {0};
    levelStart = {0};
  }
};

}  // namespace crease
