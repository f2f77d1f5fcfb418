#include "engine/src/sheet_topology.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "ecs/vec.hpp"

namespace crease {
namespace {

Vec3d toD(const Vec3& v) { return {double(v.x), double(v.y), double(v.z)}; }
uint64_t edgeKey(uint32_t a, uint32_t b) { return (uint64_t(std::min(a, b)) << 32) | std::max(a, b); }
Status meshError(std::string m) { return Status::error(StatusCode::kInvalidMesh, std::move(m)); }

struct EdgeUse {
  uint32_t edge;        // index into SheetTopology::edges
  uint32_t faces[2];    // faces using it
  uint32_t opposite[2]; // their vertex opposite the edge
  bool forward[2];      // whether the face runs min -> max along it
  int count;
};

}  // namespace

Status buildSheetTopology(std::span<const Vec3> positions, std::span<const std::array<uint32_t, 3>> triangles,
                          SheetTopology* out) {
  const size_t n = positions.size();
  if (n == 0) return meshError("mesh has no vertices");
  if (triangles.empty()) return meshError("mesh has no triangles");
  for (size_t i = 0; i < n; ++i) {
    const Vec3& p = positions[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
      return meshError("vertex " + std::to_string(i) + " has a non-finite coordinate");
  }

  SheetTopology t;
  t.vertexArea.assign(n, 0.0);
  std::vector<double> faceArea(triangles.size());
  std::unordered_map<uint64_t, uint32_t> faceSeen;  // sorted triple hash -> face, for duplicates
  std::unordered_map<uint64_t, EdgeUse> uses;
  uses.reserve(triangles.size() * 2);

  for (size_t f = 0; f < triangles.size(); ++f) {
    const auto& tri = triangles[f];
    const std::string name = "triangle " + std::to_string(f);
    for (uint32_t v : tri)
      if (v >= n) return meshError(name + " uses vertex " + std::to_string(v) + ", but the mesh has " + std::to_string(n));
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) return meshError(name + " repeats a vertex");
    const Vec3d a = toD(positions[tri[0]]), b = toD(positions[tri[1]]), c = toD(positions[tri[2]]);
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    if (!(area >= 1e-10 * longest) || area <= 0)
      return meshError(name + " is degenerate (area " + std::to_string(area) + " m^2)");
    faceArea[f] = area;
    for (uint32_t v : tri) t.vertexArea[v] += area / 3.0;

    std::array<uint32_t, 3> s = tri;
    std::sort(s.begin(), s.end());
    const uint64_t key = (uint64_t(s[0]) * 2654435761u) ^ (uint64_t(s[1]) << 21) ^ (uint64_t(s[2]) << 42);
    auto [it, fresh] = faceSeen.emplace(key, uint32_t(f));
    if (!fresh) {
      std::array<uint32_t, 3> o = triangles[it->second];
      std::sort(o.begin(), o.end());
      if (o == s) return meshError(name + " duplicates triangle " + std::to_string(it->second));
    }

    for (int k = 0; k < 3; ++k) {
      const uint32_t va = tri[k], vb = tri[(k + 1) % 3], vo = tri[(k + 2) % 3];
      auto [u, isNew] = uses.try_emplace(edgeKey(va, vb));
      EdgeUse& e = u->second;
      if (isNew) {
        e.edge = uint32_t(t.edges.size());
        e.count = 0;
        t.edges.push_back({va, vb});
        t.edgeArea.push_back(0.0);
      }
      if (e.count == 2)
        return meshError("edge (" + std::to_string(va) + ", " + std::to_string(vb) + ") is non-manifold: used by triangles " +
                         std::to_string(e.faces[0]) + ", " + std::to_string(e.faces[1]) + " and " + std::to_string(f));
      e.faces[e.count] = uint32_t(f);
      e.opposite[e.count] = vo;
      e.forward[e.count] = va < vb;
      ++e.count;
      t.edgeArea[e.edge] += area / 3.0;
    }
  }
  for (size_t i = 0; i < n; ++i)
    if (t.vertexArea[i] == 0.0) return meshError("vertex " + std::to_string(i) + " is used by no triangle");

  // Stencils in edge order (deterministic): x0 -> x1 runs along triangle 0's winding.
  std::vector<const EdgeUse*> byEdge(t.edges.size());
  for (const auto& [key, e] : uses) byEdge[e.edge] = &e;
  for (const EdgeUse* e : byEdge) {
    if (e->count != 2) continue;
    if (e->forward[0] == e->forward[1])
      return meshError("triangles " + std::to_string(e->faces[0]) + " and " + std::to_string(e->faces[1]) +
                       " are wound inconsistently across edge (" + std::to_string(t.edges[e->edge][0]) + ", " +
                       std::to_string(t.edges[e->edge][1]) + ")");
    const uint32_t lo = std::min(t.edges[e->edge][0], t.edges[e->edge][1]);
    const uint32_t hi = std::max(t.edges[e->edge][0], t.edges[e->edge][1]);
    const int first = e->forward[0] ? 0 : 1;  // the face that runs lo -> hi
    t.stencils.push_back({lo, hi, e->opposite[first], e->opposite[1 - first]});
  }
  *out = std::move(t);
  return Status::success();
}

}  // namespace crease
