#pragma once
// Wavefront OBJ triangle meshes: `v x y z` and `f a b c` (a, a/t, a/t/n, a//n, negative
// indices). Other statements (vn, vt, o, g, s, usemtl, mtllib, comments) are ignored.
#include <array>
#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "crease/types.hpp"

namespace crease {

struct ObjMesh {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
};

// Throws SceneError naming the file and line on malformed input (not a triangle mesh,
// no faces, an index out of range, a non-finite coordinate, more than maxVertices).
ObjMesh loadObj(const std::filesystem::path& file, size_t maxVertices);
// The same from a stream; `name` is what the messages call it.
ObjMesh parseObj(std::istream& in, const std::string& name, size_t maxVertices);

}  // namespace crease
