#pragma once
// Self-collision (DESIGN 1.5; docs/solver.md, "Collision"): a vertex v and a triangle of the
// same sheet that may come closer than the collision thickness t_c become an inequality
// between v and q, the triangle's closest point, found anew at every projection. Over the face
// v keeps n . (v - q) >= t_c on the side it started on; beside it, |v - q| >= t_c. Optional
// edge-edge pairs (kSystemSelfCollisionEdges) keep two edges' closest points t_c apart. The
// weights sum to zero (momentum is conserved between free particles); solved as hard XPBD
// constraints in the sweep, serially. Pairs whose vertices are neighbours are skipped (across
// a tight crease they are closer than t_c by construction). Candidates come from a spatial
// hash of swept boxes (counting sort, O(n)), rebuilt every substep.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "ecs/particle_store.hpp"

namespace crease {

struct SelfContact {
  std::array<uint32_t, 4> particles;  // the vertex, then the triangle
  Vec3f faceNormal;                   // unit, the triangle's at the substep's start, towards the vertex's side
  float thickness;                    // the gap it keeps, m: t_c, or less while a close pair separates
  float friction;                     // Coulomb coefficient between the layers
  bool startsOverFace;                // its closest point was inside the face at the substep's start
  bool edgeEdge = false;              // two edges (a0, a1, b0, b1), not a vertex and a triangle
  float normalShift = 0;              // relative normal correction so far this substep, m
  Vec3f frictionShift = Vec3f::Zero();  // relative tangential correction by friction so far, m
};

// What self-collision needs of a sheet, in global particle indices, built once.
struct SelfCollisionMesh {
  uint32_t begin = 0, end = 0;  // the sheet's particles
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<std::array<uint32_t, 2>> edges;  // for the hash's cell size
  std::vector<uint32_t> neighbourStart, neighbours;  // sorted vertex neighbours (CSR from begin)
  bool adjacent(uint32_t a, uint32_t b) const;
};
SelfCollisionMesh buildSelfCollisionMesh(std::span<const std::array<uint32_t, 3>> localTriangles, uint32_t begin,
                                         uint32_t count);

// Layers that start a substep closer than t_c separate at no more than this (m/s).
inline constexpr float kMaxSeparationSpeed = 0.2f;

// Appends the vertex-triangle contacts of one sheet for a substep of h seconds, and with
// edgeEdge its edge-edge contacts after them.
void findSelfContacts(const ParticleStore& ps, const SelfCollisionMesh& mesh, float thickness, float friction, float h,
                      bool edgeEdge, std::vector<SelfContact>& contacts);

// One Gauss-Seidel pass: push the vertex out of the triangle's slab, then Coulomb friction
// on their relative motion over the substep, kept as a total as solveContacts does.
void solveSelfContacts(ParticleStore& ps, std::vector<SelfContact>& contacts);
// The same for one contact; returns whether it moved a particle.
bool solveSelfContact(ParticleStore& ps, SelfContact& c);

}  // namespace crease
