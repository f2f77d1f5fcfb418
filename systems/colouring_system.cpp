#include "systems/colouring_system.hpp"

#include <algorithm>
#include <bit>

namespace crease {
namespace {

constexpr int kOverflow = Colouring::kMaxColours;

// Greedy colouring in constraint order: each takes the smallest colour none of its written
// particles has yet. Returns the number of colours used.
template <size_t N>
int greedy(std::span<const std::array<uint32_t, N>> constraints, std::span<const uint8_t> written,
           std::vector<uint8_t>& colour) {
  std::vector<uint64_t> used(written.size(), 0);
  int colours = 0;
  for (size_t c = 0; c < constraints.size(); ++c) {
    uint64_t taken = 0;
    for (uint32_t p : constraints[c])
      if (written[p]) taken |= used[p];
    const int slot = taken == ~uint64_t(0) ? kOverflow : std::countr_one(taken);
    colour[c] = uint8_t(slot);
    if (slot == kOverflow) continue;
    colours = std::max(colours, slot + 1);
    for (uint32_t p : constraints[c])
      if (written[p]) used[p] |= uint64_t(1) << slot;
  }
  return colours;
}

template <size_t N>
Colouring colourConstraintsImpl(std::span<const std::array<uint32_t, N>> constraints, std::span<const uint8_t> written) {
  const size_t n = constraints.size();
  std::vector<uint8_t> colour(n);
  int colours = greedy<N>(constraints, written, colour);

  // Lower bound: the most constraints that write one particle.
  int lowerBound = 0;
  {
    std::vector<uint32_t> degree(written.size(), 0);
    for (const auto& c : constraints)
      for (uint32_t p : c)
        if (written[p]) lowerBound = std::max(lowerBound, int(++degree[p]));
  }

  std::vector<uint32_t> count(kOverflow + 1, 0);
  for (uint8_t c : colour) ++count[c];
  // A tail of tiny colours (under 1/16 of the largest) is not worth a parallel pass: it joins
  // the overflow set, solved serially after the colours. On `alternating` grids the greedy
  // order leaves an 18th bend colour of 3.5% of the largest; serially it costs 0.2% of a sweep.
  const uint32_t largest = colours ? *std::max_element(count.begin(), count.begin() + colours) : 0;
  while (colours > 1 && count[colours - 1] * 16 < largest) {
    --colours;
    for (uint8_t& c : colour)
      if (c == colours) c = kOverflow;
    count[kOverflow] += count[colours];
    count[colours] = 0;
  }

  Colouring out;
  out.colours = colours;
  out.hasOverflow = count[kOverflow] > 0;
  const int ranges = colours + (out.hasOverflow ? 1 : 0);
  out.colourStart.assign(ranges + 1, 0);
  for (int r = 0; r < ranges; ++r) out.colourStart[r + 1] = out.colourStart[r] + count[r < colours ? r : kOverflow];
  // Within a colour, constraints keep their relative order (locality, determinism).
  std::vector<uint32_t> cursor(out.colourStart.begin(), out.colourStart.end() - 1);
  out.order.resize(n);
  for (size_t c = 0; c < n; ++c) out.order[cursor[colour[c] == kOverflow ? colours : colour[c]]++] = uint32_t(c);
  out.lowerBound = lowerBound;
  return out;
}

}  // namespace

Colouring colourConstraints(std::span<const std::array<uint32_t, 2>> c, std::span<const uint8_t> w) {
  return colourConstraintsImpl<2>(c, w);
}
Colouring colourConstraints(std::span<const std::array<uint32_t, 4>> c, std::span<const uint8_t> w) {
  return colourConstraintsImpl<4>(c, w);
}

}  // namespace crease
