#pragma once
// Self-collision (DESIGN 1.5): a vertex v and a triangle (a, b, c) of the same sheet that may
// come closer than the collision thickness t_c during the substep become an inequality
// between v and q = b0 a + b1 b + b2 c, the triangle's point closest to the vertex, with
// weights w = (1, -b0, -b1, -b2) on (v, a, b, c). The closest point is found anew at every
// projection. Over (or under) the face the vertex keeps its height n . (v - q) >= t_c, with n
// the face's unit normal at the start of the substep on the side the vertex started on: it
// stays on that side, pushed back, never through. Beside the face it keeps its distance
// |v - q| >= t_c from the nearest edge, pushed along v - q, while on its own side of the
// plane; past it, the neighbouring triangle's face pushes it back, or this face's normal if
// the vertex started over this face. (A pair that starts closer than t_c keeps a smaller gap
// for a while: kMaxSeparationSpeed.) With kSystemSelfCollisionEdges, two edges whose closest
// points lie inside both become the same kind of inequality, weights (1 - s, s, t - 1, -t) on
// (a0, a1, b0, b1): kept t_c apart along the normal of both edges at the substep's start, on
// the side they started on, while the closest points stay inside the edges. They hold edges
// that cross where no vertex is near a face, but cost a second hash every substep and fight
// the seed's folded corner (docs/solver.md, "Collision"), so a sheet asks for them.
// The weights sum to zero, so between free particles linear momentum is conserved (a pinned
// or driven one takes what it is given). Projected as a hard XPBD constraint in the
// Gauss-Seidel sweep, serially in a fixed order (colouring the contacts every substep was
// measured slower on the crumple: docs/solver.md, "Collision"). A pinned or driven vertex
// is not moved, but it pushes the triangle. Pairs that share a vertex, or whose vertices are
// neighbours, are skipped: across a crease folded tighter than t_c they are closer than t_c
// by construction, and pushing them apart would only fight the fold.
// Candidates come from a spatial hash of swept boxes, bucketed by a counting sort (O(n) time
// and memory), rebuilt every substep.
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
// on their relative motion over the substep, kept as a total as solveBoxContacts does.
void solveSelfContacts(ParticleStore& ps, std::vector<SelfContact>& contacts);
// The same for one contact; returns whether it moved a particle.
bool solveSelfContact(ParticleStore& ps, SelfContact& c);

}  // namespace crease
