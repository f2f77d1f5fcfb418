#pragma once
// Colliders: spheres, capsules, half-spaces and one-sided triangle meshes, each moved only by a
// translation (keyframes). Found like boxes: a particle whose motion relative to the collider
// over the substep enters it, or that is inside it or within the detection margin, gets a
// contact, the plane n . p >= offset tangent where it entered (or nearest, if it started
// inside); box_collision_system.hpp solves it with the boxes' contacts.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "ecs/particle_store.hpp"
#include "systems/box_collision_system.hpp"

namespace crease {

// A triangle mesh and its bounding-volume hierarchy (binary, a few triangles a leaf).
struct MeshBvh {
  struct Node {
    Vec3f lo, hi;
    uint32_t first, count;  // a leaf: order[first, first + count); else children first and first + 1
  };
  std::vector<Vec3f> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<Vec3f> normals;  // unit, the side counter-clockwise triangles face: outside
  std::vector<Node> nodes;     // nodes[0] is the root
  std::vector<uint32_t> order;

  // Builds over triangles of positive area (the caller checks).
  MeshBvh(std::vector<Vec3f> vertices, std::vector<std::array<uint32_t, 3>> triangles);
};

enum class ColliderKind : uint8_t { kSphere, kCapsule, kPlane, kMesh };

// A collider's shape where it was added (translation zero). Sphere: centre a. Capsule: the
// segment a-b. Plane: through a, outward unit normal b, solid below. Mesh: *mesh.
struct ColliderGeometry {
  ColliderKind kind = ColliderKind::kSphere;
  Vec3f a = Vec3f::Zero(), b = Vec3f::Zero();
  float radius = 0;
  std::shared_ptr<const MeshBvh> mesh;  // shared: a world's copies need not copy it
  Vec3f lo, hi;                         // bounds (infinite for a plane)
};

struct ColliderState {
  Vec3f translation;   // m, from where it was added, at the end of the substep
  Vec3f displacement;  // m, over the substep
  float friction;      // Coulomb coefficient
};

// The plane particle p gets from collider g (its shape at the origin) given its position s at
// the substep's start, both in the collider's own frame: a contact if p is inside the shape
// grown by `reach`, or s -> p entered it. A vertex behind a mesh's triangle counts as inside
// down to `band`; deeper, it is taken to be on the far side of an open mesh, and beside an
// edge or a corner (past an open mesh's rim) outside. Whether there is one.
bool colliderPlane(const ColliderGeometry& g, const Vec3f& s, const Vec3f& p, float reach, float band, Vec3f* normal,
                   float* offset);

// How deep point p (the collider's frame) is inside the shape; under 0 outside. For a mesh,
// depth behind its nearest triangle (inside it, not beside an edge) down to `band`, else
// -infinity.
float colliderDepth(const ColliderGeometry& g, const Vec3f& p, float band);

// Appends contacts between particles [begin, end) (free ones) and collider c, numbered `body`
// in the contacts. radius: the sheet's half-thickness; margin: its detection margin.
void findColliderContacts(const ParticleStore& ps, size_t begin, size_t end, const ColliderGeometry& g,
                          const ColliderState& c, uint32_t body, float margin, float radius, float band,
                          float friction, std::vector<Contact>& contacts);

// One particle's contact, if any (the last box pass's push-out).
void findColliderContact(const ParticleStore& ps, uint32_t i, const ColliderGeometry& g, const ColliderState& c,
                         uint32_t body, float reach, float radius, float band, float friction,
                         std::vector<Contact>& contacts);

}  // namespace crease
