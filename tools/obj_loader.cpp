#include "tools/obj_loader.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "tools/scene_error.hpp"

namespace crease {
namespace {

bool parseIndex(const std::string& token, long vertexCount, uint32_t* out) {
  const std::string head = token.substr(0, token.find('/'));
  long value = 0;
  const auto [end, ec] = std::from_chars(head.data(), head.data() + head.size(), value);
  if (ec != std::errc() || end != head.data() + head.size() || value == 0) return false;
  const long index = value > 0 ? value - 1 : vertexCount + value;  // negative: relative to the end
  if (index < 0 || index >= vertexCount) return false;
  *out = uint32_t(index);
  return true;
}

}  // namespace

ObjMesh loadObj(const std::filesystem::path& file, size_t maxVertices) {
  const std::string name = file.string();
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw SceneError(name + ": is a directory, not a mesh file");
  if (std::filesystem::exists(file, ec) && !std::filesystem::is_regular_file(file, ec))
    throw SceneError(name + ": is not a regular file (a device or a pipe would never end)");
  std::ifstream in(file);
  if (!in) throw SceneError(name + ": cannot open the mesh file");
  return parseObj(in, name, maxVertices);
}

ObjMesh parseObj(std::istream& in, const std::string& name, size_t maxVertices) {
  ObjMesh mesh;
  std::string line;
  for (int lineNo = 1; std::getline(in, line); ++lineNo) {
    const std::string where = name + ":" + std::to_string(lineNo) + ": ";
    std::istringstream s(line);
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      double c[3];
      std::string token;
      for (double& v : c) {
        if (!(s >> token)) throw SceneError(where + "vertex needs three coordinates");
        char* end = nullptr;
        v = std::strtod(token.c_str(), &end);
        if (end != token.c_str() + token.size()) throw SceneError(where + "vertex coordinate '" + token + "' is not a number");
        if (!std::isfinite(v) || std::abs(v) > 3.4e38)
          throw SceneError(where + "vertex " + std::to_string(mesh.positions.size()) + " has a non-finite coordinate");
      }
      if (mesh.positions.size() >= maxVertices)
        throw SceneError(name + ": the mesh has more than the particle limit of " + std::to_string(maxVertices) + " vertices");
      mesh.positions.push_back({float(c[0]), float(c[1]), float(c[2])});
    } else if (tag == "f") {
      std::vector<std::string> tokens;
      for (std::string t; s >> t;) tokens.push_back(t);
      if (tokens.size() != 3)
        throw SceneError(where + "face " + std::to_string(mesh.triangles.size()) + " has " + std::to_string(tokens.size()) +
                         " vertices: the mesh must be made of triangles");
      std::array<uint32_t, 3> tri;
      for (int k = 0; k < 3; ++k)
        if (!parseIndex(tokens[k], long(mesh.positions.size()), &tri[k]))
          throw SceneError(where + "face index '" + tokens[k] + "' is out of range or malformed (" +
                           std::to_string(mesh.positions.size()) + " vertices defined so far)");
      mesh.triangles.push_back(tri);
    } else if (tag == "vn" || tag == "vt" || tag == "vp" || tag == "o" || tag == "g" || tag == "s" || tag == "usemtl" ||
               tag == "mtllib" || tag == "l") {
      if (tag == "l") throw SceneError(where + "line elements are not part of a triangle mesh");
    } else {
      throw SceneError(where + "unknown OBJ statement '" + tag + "'");
    }
  }
  if (mesh.positions.empty()) throw SceneError(name + ": the mesh has no vertices");
  if (mesh.triangles.empty()) throw SceneError(name + ": the mesh has no faces");
  return mesh;
}

}  // namespace crease
