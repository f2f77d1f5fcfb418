#pragma once
// Graph colouring of constraints (DESIGN 2, "Colouring"): no two constraints of one
// colour write the same particle, so a colour can be swept in parallel and the result
// does not depend on scheduling. Greedy in constraint order with a 64-bit mask of used
// colours per particle (on grids it meets the lower bound for stretch and comes within 1-2
// of it for bending; iterated greedy passes were tried and gained nothing); particles never
// written (pinned) take no slot; what finds no free colour, and a tail of tiny colours, go
// to an overflow set that is solved serially (as Box2D v3).
#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace crease {

struct Colouring {
  static constexpr int kMaxColours = 64;
  std::vector<uint32_t> order;        // constraint indices, grouped by colour
  std::vector<uint32_t> colourStart;  // colour c is order[colourStart[c] .. colourStart[c+1]); overflow last
  int colours = 0;                    // colour count, overflow excluded
  bool hasOverflow = false;           // true when the last range is the serial overflow set
  int lowerBound = 0;                 // the most constraints writing one particle: no colouring needs fewer

  size_t rangeCount() const { return colourStart.empty() ? 0 : colourStart.size() - 1; }
};

Colouring colourConstraints(std::span<const std::array<uint32_t, 2>> constraints, std::span<const uint8_t> written);
Colouring colourConstraints(std::span<const std::array<uint32_t, 4>> constraints, std::span<const uint8_t> written);

}  // namespace crease
