#pragma once
// Jacobi sweeps (solver method `jacobi`): every constraint of a sweep reads the positions
// as they were when the sweep began; each particle then moves by the average of the
// corrections it received, scaled by a relaxation factor omega (Macklin, Mueller,
// Chentanez, Kim 2014, "Unified particle physics", section 4.2). Both passes are
// embarrassingly parallel and gather in a fixed order, so results do not depend on threads.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "ecs/edge_store.hpp"
#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"

namespace crease {

// For each particle, the correction slots (constraint * arity + vertex) that move it.
struct JacobiAdjacency {
  std::vector<uint32_t> start;  // particle i's slots are slot[start[i] .. start[i+1])
  std::vector<uint32_t> slot;
};

template <size_t N>
JacobiAdjacency buildJacobiAdjacency(std::span<const std::array<uint32_t, N>> constraints, size_t particles,
                                     std::span<const uint8_t> written) {
  JacobiAdjacency adj;
  adj.start.assign(particles + 1, 0);
  for (const auto& c : constraints)
    for (uint32_t p : c)
      if (written[p]) ++adj.start[p + 1];
  for (size_t i = 0; i < particles; ++i) adj.start[i + 1] += adj.start[i];
  adj.slot.resize(adj.start.back());
  std::vector<uint32_t> cursor(adj.start.begin(), adj.start.end() - 1);
  for (size_t k = 0; k < constraints.size(); ++k)
    for (size_t v = 0; v < N; ++v)
      if (written[constraints[k][v]]) adj.slot[cursor[constraints[k][v]]++] = uint32_t(k * N + v);
  return adj;
}

// Corrections of edges [begin, end) from the current positions: delta[2e], delta[2e+1].
void jacobiStretchCorrections(EdgeStore& es, const ParticleStore& ps, size_t begin, size_t end, float invH2,
                              Vec3f* delta);
// Corrections of stencils [begin, end): delta[4s .. 4s+3].
void jacobiBendCorrections(StencilStore& ss, const ParticleStore& ps, size_t begin, size_t end, float invH2,
                           Vec3f* delta);
// Moves particles [begin, end) by omega times the mean of their corrections.
void jacobiApply(ParticleStore& ps, const JacobiAdjacency& adj, const Vec3f* delta, size_t begin, size_t end,
                 float omega);

}  // namespace crease
