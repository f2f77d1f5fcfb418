#include "systems/colouring_system.hpp"

#include <bit>

namespace crease {
namespace {

template <size_t N>
Colouring colourGreedy(std::span<const std::array<uint32_t, N>> constraints, std::span<const uint8_t> written) {
  constexpr int kOverflow = Colouring::kMaxColours;
  std::vector<uint64_t> used(written.size(), 0);
  std::vector<uint8_t> colour(constraints.size());
  std::vector<uint32_t> count(Colouring::kMaxColours + 1, 0);
  for (size_t c = 0; c < constraints.size(); ++c) {
    uint64_t taken = 0;
    for (uint32_t p : constraints[c])
      if (written[p]) taken |= used[p];
    const int slot = taken == ~uint64_t(0) ? kOverflow : std::countr_one(taken);
    colour[c] = uint8_t(slot);
    ++count[slot];
    if (slot == kOverflow) continue;
    for (uint32_t p : constraints[c])
      if (written[p]) used[p] |= uint64_t(1) << slot;
  }
  Colouring out;
  int last = -1;
  for (int s = 0; s < Colouring::kMaxColours; ++s)
    if (count[s]) last = s;
  out.colours = last + 1;  // greedy fills colours from 0 without gaps
  out.hasOverflow = count[kOverflow] > 0;
  const int ranges = out.colours + (out.hasOverflow ? 1 : 0);
  std::vector<uint32_t> cursor(ranges + 1, 0);
  for (int s = 0; s < ranges; ++s) {
    const int slot = s < out.colours ? s : kOverflow;
    cursor[s + 1] = cursor[s] + count[slot];
  }
  out.colourStart = cursor;
  out.order.resize(constraints.size());
  for (size_t c = 0; c < constraints.size(); ++c) {
    const int s = colour[c] == kOverflow ? out.colours : colour[c];
    out.order[cursor[s]++] = uint32_t(c);
  }
  return out;
}

}  // namespace

Colouring colourConstraints(std::span<const std::array<uint32_t, 2>> c, std::span<const uint8_t> w) {
  return colourGreedy<2>(c, w);
}
Colouring colourConstraints(std::span<const std::array<uint32_t, 4>> c, std::span<const uint8_t> w) {
  return colourGreedy<4>(c, w);
}

}  // namespace crease
