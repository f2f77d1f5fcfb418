#pragma once
// Long-range attachments (Kim, Chentanez, Mueller 2012, "Long range attachments - a
// method to simulate inextensible clothing in computer games"). Gauss-Seidel carries
// tension across a sheet one constraint at a time, so a sheet hung from a few pins
// stretches near them (the classic PBD stretchiness). An inextensible sheet can never
// put a particle farther from a pin than its rest distance, so each free particle is
// tied to its nearest pins by the unilateral constraint |p - a| <= L, projected onto the
// free particle alone (the pin has w = 0). Rest distances are straight lines on the rest
// sheet: exact for convex flat sheets, conservative (tighter) across holes or notches.
#include <cmath>
#include <array>
#include <cstdint>
#include <vector>

#include "ecs/particle_store.hpp"
#include "ecs/tether_store.hpp"

namespace crease {

inline void solveTethers(const TetherStore& ts, ParticleStore& ps, size_t begin, size_t end) {
  for (size_t t = begin; t < end; ++t) {
    if (ps.inverseMass(ts.particle[t]) == 0.0f) continue;  // driven by a handle now
    const Vec3f anchor = ps.p(ts.anchor[t]);
    const Vec3f d = ps.p(ts.particle[t]) - anchor;
    const float len2 = d.squaredNorm(), l = ts.length[t];
    if (len2 <= l * l) continue;
    ps.p(ts.particle[t]) = anchor + d * (l / std::sqrt(len2));
  }
}

// Ties every free particle of [begin, end) to its `perParticle` nearest pinned particles
// of the same range and the same connected piece of the mesh (joined by `edges`; a pin on
// another piece does not hold it), by rest distance. Pins are subsampled to at most
// kMaxAnchors candidates so building stays O(n) for pin regions of any size.
void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned,
                  const std::vector<std::array<uint32_t, 2>>& edges,
                  const std::vector<std::pair<uint32_t, uint32_t>>& sheetRanges, int perParticle, TetherStore& out);

}  // namespace crease
