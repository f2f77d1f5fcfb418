#include "engine/src/sheet_topology.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "ecs/vec.hpp"

namespace crease {
namespace {

Vec3d toD(const Vec3& v) { return {double(v.x), double(v.y), double(v.z)}; }
Status meshError(std::string m) { return Status::error(StatusCode::kInvalidMesh, std::move(m)); }

// One side of a triangle: sorting these by key groups the faces that share an edge
// without a hash table (12 bytes each: memory stays proportional to the mesh).
struct HalfEdge {
  uint32_t lo, hi;    // the edge's vertices, lo < hi
  uint32_t faceSide;  // face * 3 + k: the side from tri[k] to tri[(k + 1) % 3]
};

std::string edgeName(uint32_t a, uint32_t b) { return "edge (" + std::to_string(a) + ", " + std::to_string(b) + ")"; }

}  // namespace

Status buildSheetTopology(std::span<const Vec3> positions, std::span<const std::array<uint32_t, 3>> triangles,
                          SheetTopology* out) {
  const size_t n = positions.size();
  if (n == 0) return meshError("mesh has no vertices");
  if (triangles.empty()) return meshError("mesh has no triangles");
  if (triangles.size() > (size_t(UINT32_MAX) / 3)) return meshError("mesh has too many triangles");
  for (size_t i = 0; i < n; ++i) {
    const Vec3& p = positions[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
      return meshError("vertex " + std::to_string(i) + " has a non-finite coordinate");
  }

  SheetTopology t;
  t.vertexArea.assign(n, 0.0f);
  std::vector<HalfEdge> sides;
  sides.reserve(triangles.size() * 3);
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
    for (uint32_t v : tri) t.vertexArea[v] += float(area / 3.0);
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t va = tri[k], vb = tri[(k + 1) % 3];
      sides.push_back({std::min(va, vb), std::max(va, vb), uint32_t(f) * 3 + k});
    }
  }

  // Edges in (lo, hi) order: deterministic, and near in memory for nearby vertices.
  std::sort(sides.begin(), sides.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.faceSide < y.faceSide;
  });
  // Count edges and interior edges first so the outputs are allocated exactly once.
  size_t edgeCount = 0, interiorCount = 0;
  for (size_t g = 0; g < sides.size(); ++edgeCount) {
    size_t e = g + 1;
    while (e < sides.size() && sides[e].lo == sides[g].lo && sides[e].hi == sides[g].hi) ++e;
    interiorCount += e - g == 2;
    g = e;
  }
  t.edges.reserve(edgeCount);
  t.edgeArea.reserve(edgeCount);
  t.stencils.reserve(interiorCount);
  auto opposite = [&](const HalfEdge& h) { return triangles[h.faceSide / 3][(h.faceSide % 3 + 2) % 3]; };
  auto forward = [&](const HalfEdge& h) { return triangles[h.faceSide / 3][h.faceSide % 3] == h.lo; };
  auto faceArea = [&](const HalfEdge& h) {
    const auto& tri = triangles[h.faceSide / 3];
    const Vec3d a = toD(positions[tri[0]]), b = toD(positions[tri[1]]), c = toD(positions[tri[2]]);
    return 0.5 * (b - a).cross(c - a).norm();
  };
  for (size_t g = 0; g < sides.size();) {
    size_t e = g + 1;
    while (e < sides.size() && sides[e].lo == sides[g].lo && sides[e].hi == sides[g].hi) ++e;
    const HalfEdge& h0 = sides[g];
    for (size_t i = g; i < e; ++i)
      for (size_t j = i + 1; j < e; ++j)
        if (opposite(sides[i]) == opposite(sides[j]))
          return meshError("triangle " + std::to_string(sides[j].faceSide / 3) + " duplicates triangle " +
                           std::to_string(sides[i].faceSide / 3));
    if (e - g > 2)
      return meshError(edgeName(h0.lo, h0.hi) + " is non-manifold: used by triangles " + std::to_string(sides[g].faceSide / 3) +
                       ", " + std::to_string(sides[g + 1].faceSide / 3) + " and " + std::to_string(sides[g + 2].faceSide / 3));
    double area = 0;
    for (size_t i = g; i < e; ++i) area += faceArea(sides[i]) / 3.0;
    t.edges.push_back({h0.lo, h0.hi});
    t.edgeArea.push_back(float(area));
    if (e - g == 2) {
      const HalfEdge& h1 = sides[g + 1];
      if (forward(h0) == forward(h1))
        return meshError("triangles " + std::to_string(h0.faceSide / 3) + " and " + std::to_string(h1.faceSide / 3) +
                         " are wound inconsistently across " + edgeName(h0.lo, h0.hi));
      // x0 -> x1 runs along triangle 0's winding.
      const HalfEdge& first = forward(h0) ? h0 : h1;
      const HalfEdge& second = forward(h0) ? h1 : h0;
      t.stencils.push_back({h0.lo, h0.hi, opposite(first), opposite(second)});
    }
    g = e;
  }
  for (size_t i = 0; i < n; ++i)
    if (t.vertexArea[i] == 0.0f) return meshError("vertex " + std::to_string(i) + " is used by no triangle");
  *out = std::move(t);
  return Status::success();
}

}  // namespace crease
