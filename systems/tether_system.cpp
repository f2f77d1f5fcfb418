#include "systems/tether_system.hpp"

#include <algorithm>
#include <array>

namespace crease {

void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned,
                  const std::vector<std::array<uint32_t, 2>>& edges,
                  const std::vector<std::pair<uint32_t, uint32_t>>& sheetRanges, TetherStore& out) {
  // Connected pieces (union-find with path halving; the smaller index becomes the root).
  std::vector<uint32_t> piece(ps.size());
  for (uint32_t i = 0; i < piece.size(); ++i) piece[i] = i;
  auto root = [&](uint32_t i) {
    while (piece[i] != i) i = piece[i] = piece[piece[i]];
    return i;
  };
  for (const auto& [a, b] : edges) {
    const uint32_t ra = root(a), rb = root(b);
    if (ra != rb) piece[std::max(ra, rb)] = std::min(ra, rb);
  }
  constexpr size_t kMaxAnchors = 256;
  out.clear();
  for (const auto& [begin, end] : sheetRanges) {
    // Each piece's pins, sampled down to kMaxAnchors per piece: (piece, pin) sorted.
    std::vector<std::pair<uint32_t, uint32_t>> pins;
    for (uint32_t i = begin; i < end; ++i)
      if (pinned[i]) pins.push_back({root(i), i});
    if (pins.empty()) continue;
    std::sort(pins.begin(), pins.end());
    std::vector<std::pair<uint32_t, uint32_t>> anchors;
    for (size_t first = 0; first < pins.size();) {
      size_t last = first;
      while (last < pins.size() && pins[last].first == pins[first].first) ++last;
      const size_t stride = (last - first + kMaxAnchors - 1) / kMaxAnchors;
      for (size_t k = first; k < last; k += stride) anchors.push_back(pins[k]);
      first = last;
    }
    std::vector<std::pair<float, uint32_t>> nearest;
    for (uint32_t i = begin; i < end; ++i) {
      // Structure alone decides (a particle a handle drives now is tethered too; the solve
      // skips it while its mass is zero), so a rebake never changes the tethers.
      if (pinned[i]) continue;
      nearest.clear();
      const uint32_t piece = root(i);
      const auto from = std::lower_bound(anchors.begin(), anchors.end(), std::pair{piece, 0u});
      for (auto a = from; a != anchors.end() && a->first == piece; ++a)
        nearest.push_back({(ps.rest[i] - ps.rest[a->second]).norm(), a->second});
      if (nearest.empty()) continue;
      const size_t k = std::min(nearest.size(), size_t(2));
      std::partial_sort(nearest.begin(), nearest.begin() + k, nearest.end());
      const auto& second = nearest[k - 1];  // the first again where the piece has one pin
      out.particle.push_back(i);
      out.anchor.push_back({nearest[0].second, second.second});
      out.length.push_back({nearest[0].first, second.first});
    }
  }
}

}  // namespace crease
