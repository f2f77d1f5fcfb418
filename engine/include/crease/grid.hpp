#pragma once
// Generated rectangular sheets in the x-z plane (DESIGN 3.3), normals along +y.
#include <array>
#include <cstdint>
#include <vector>

#include "crease/types.hpp"

namespace crease {

enum class GridPattern {
  kRegular,      // every cell split along its (x min, z min)-(x max, z max) diagonal
  kAlternating,  // diagonals flipped cell by cell like a checkerboard
  kEquilateral,  // odd rows shifted by half a spacing (one more particle, row ends kept on the edges)
};

struct GridDesc {
  float sizeX = 0.2f, sizeZ = 0.2f;  // m, > 0
  int resolutionX = 21, resolutionZ = 21;  // particles along x (even rows) and z, >= 2
  GridPattern pattern = GridPattern::kRegular;
  Vec3 origin;  // position of the (x min, z min) corner, m
  // m, finite: the middle raised this far along +y (negative: lowered), falling as
  // cos(pi u) cos(pi w) (u, w the offsets from the middle as fractions of the size) to none on
  // the edges. A sheet is never perfectly flat: a flat one crushed in its plane stores the
  // crush until something breaks its symmetry, then snaps (docs/stress.md, "The crumple"). Its rest
  // shape keeps the dome.
  float dome = 0.0f;
};

struct GridMesh {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<uint32_t> rowStart;  // first particle of each row along z, plus one past the end
};

// Particle count a grid would have, without building it (for limits checked before allocation).
uint64_t gridParticleCount(const GridDesc& desc);
Status makeGrid(const GridDesc& desc, GridMesh* out);

}  // namespace crease
