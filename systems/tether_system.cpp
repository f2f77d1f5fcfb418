#include "systems/tether_system.hpp"

#include <algorithm>
#include <array>

namespace crease {

void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned,
                  const std::vector<std::array<uint32_t, 2>>& edges,
                  const std::vector<std::pair<uint32_t, uint32_t>>& sheetRanges, int perParticle, TetherStore& out) {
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
  constexpr int kMaxPerParticle = 4;
  perParticle = std::min(perParticle, kMaxPerParticle);
  out.clear();
  // slots[k] collects the k-th tether of every particle.
  std::vector<std::vector<std::array<uint32_t, 2>>> slots(perParticle);
  std::vector<std::vector<float>> lengths(perParticle);
  for (const auto& [begin, end] : sheetRanges) {
    std::vector<uint32_t> anchors;
    for (uint32_t i = begin; i < end; ++i)
      if (pinned[i]) anchors.push_back(i);
    if (anchors.empty()) continue;
    if (anchors.size() > kMaxAnchors) {
      std::vector<uint32_t> sampled;
      const size_t stride = (anchors.size() + kMaxAnchors - 1) / kMaxAnchors;
      for (size_t k = 0; k < anchors.size(); k += stride) sampled.push_back(anchors[k]);
      anchors.swap(sampled);
    }
    std::vector<std::pair<float, uint32_t>> nearest;
    for (uint32_t i = begin; i < end; ++i) {
      if (pinned[i] || ps.inverseMass(i) == 0.0f) continue;
      nearest.clear();
      for (uint32_t a : anchors)
        if (root(a) == root(i)) nearest.push_back({(ps.rest[i] - ps.rest[a]).norm(), a});
      const size_t k = std::min(nearest.size(), size_t(perParticle));
      std::partial_sort(nearest.begin(), nearest.begin() + k, nearest.end());
      for (size_t s = 0; s < k; ++s) {
        slots[s].push_back({i, nearest[s].second});
        lengths[s].push_back(nearest[s].first);
      }
    }
  }
  for (int s = 0; s < perParticle; ++s) {
    for (size_t t = 0; t < slots[s].size(); ++t) {
      out.particle.push_back(slots[s][t][0]);
      out.anchor.push_back(slots[s][t][1]);
      out.length.push_back(lengths[s][t]);
    }
    out.slotStart.push_back(uint32_t(out.particle.size()));
  }
}

}  // namespace crease
