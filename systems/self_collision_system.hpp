#pragma once
// Self-collision (DESIGN 1.5): a vertex and a triangle of the same sheet that do not share
// a vertex, that may come closer than the collision thickness t_c during the substep,
// become the inequality constraint
//   C = n . (p_v - (b0 p_a + b1 p_b + b2 p_c)) - t_c >= 0
// with (b0, b1, b2) the barycentric coordinates of the triangle's point closest to the
// vertex and n the unit direction from that point to the vertex, both at the start of the
// substep: the vertex stays on the side it started on, pushed back, never through. The
// constraint is linear in the positions (gradients n for the vertex, -b_i n for the
// triangle; the b_i sum to one and the push is along the line between the two points, so
// linear and angular momentum are conserved), projected as a hard XPBD constraint in the
// Gauss-Seidel sweep, serially in a fixed order.
// Candidates come from a spatial hash of the triangles' swept boxes, bucketed by a counting
// sort (O(n) time and memory), rebuilt every substep.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "ecs/particle_store.hpp"

namespace crease {

struct SelfContact {
  uint32_t vertex;
  std::array<uint32_t, 3> triangle;
  Vec3f normal;               // n: from the closest point to the vertex, at the substep's start
  std::array<float, 3> bary;  // the closest point's barycentric coordinates (sum to one)
  float thickness;            // t_c, m
};

// Vertex neighbours of a sheet (CSR over global particle indices from `begin`), sorted.
struct VertexNeighbours {
  uint32_t begin = 0;
  std::vector<uint32_t> start, list;
  bool adjacent(uint32_t a, uint32_t b) const;
};
VertexNeighbours buildVertexNeighbours(std::span<const std::array<uint32_t, 3>> triangles, uint32_t begin, uint32_t end);

// Appends the contacts of one sheet (triangles in global particle indices). A vertex is not
// tested against triangles it shares a vertex or an edge-neighbour with: across a crease
// folded tighter than t_c those are closer than t_c by construction, and pushing them apart
// would only fight the fold.
void findSelfContacts(const ParticleStore& ps, std::span<const std::array<uint32_t, 3>> triangles,
                      const VertexNeighbours& neighbours, uint32_t particleBegin, uint32_t particleEnd, float thickness,
                      std::vector<SelfContact>& contacts);

void solveSelfContacts(ParticleStore& ps, const std::vector<SelfContact>& contacts);

}  // namespace crease
