#include "systems/intersection_check.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

namespace crease {
namespace {

// Does segment a-b cross triangle (p0, p1, p2)? Moeller-Trumbore with the segment as a ray.
bool segmentHitsTriangle(const Vec3d& a, const Vec3d& b, const Vec3d& p0, const Vec3d& p1, const Vec3d& p2) {
  const Vec3d dir = b - a, e1 = p1 - p0, e2 = p2 - p0;
  const Vec3d pv = dir.cross(e2);
  const double det = e1.dot(pv);
  const double scale = e1.norm() * e2.norm() * dir.norm();
  if (std::abs(det) <= 1e-12 * scale) return false;  // parallel or coplanar: not counted
  const double inv = 1.0 / det;
  const Vec3d tv = a - p0;
  const double u = tv.dot(pv) * inv;
  if (u < 0 || u > 1) return false;
  const Vec3d qv = tv.cross(e1);
  const double v = dir.dot(qv) * inv;
  if (v < 0 || u + v > 1) return false;
  const double t = e2.dot(qv) * inv;
  return t >= 0 && t <= 1;
}

bool trianglesIntersect(const std::array<Vec3d, 3>& s, const std::array<Vec3d, 3>& t) {
  for (int k = 0; k < 3; ++k) {
    if (segmentHitsTriangle(s[k], s[(k + 1) % 3], t[0], t[1], t[2])) return true;
    if (segmentHitsTriangle(t[k], t[(k + 1) % 3], s[0], s[1], s[2])) return true;
  }
  return false;
}

}  // namespace

int64_t countSelfIntersections(std::span<const Vec3f> x, std::span<const std::array<uint32_t, 3>> tris) {
  const size_t n = tris.size();
  if (n < 2) return 0;
  std::vector<Vec3f> lo(n), hi(n);
  double extent = 0;
  for (size_t f = 0; f < n; ++f) {
    const Vec3f a = x[tris[f][0]], b = x[tris[f][1]], c = x[tris[f][2]];
    lo[f] = a.cwiseMin(b).cwiseMin(c);
    hi[f] = a.cwiseMax(b).cwiseMax(c);
    extent += double((hi[f] - lo[f]).maxCoeff());
  }
  if (!std::isfinite(extent)) return 0;
  // Uniform cells about twice the mean triangle size; a triangle is listed in every cell its
  // box overlaps. Sorting the list groups each cell's triangles (no hash table).
  const float cell = float(std::max(2.0 * extent / double(n), 1e-9));
  struct Entry {
    int32_t i, j, k;
    uint32_t tri;
  };
  auto cellOf = [&](const Vec3f& p) {
    return Eigen::Vector3i(int(std::floor(p.x() / cell)), int(std::floor(p.y() / cell)), int(std::floor(p.z() / cell)));
  };
  std::vector<Entry> entries;
  entries.reserve(n * 2);
  for (size_t f = 0; f < n; ++f) {
    if ((hi[f] - lo[f]).maxCoeff() > 64.0f * cell) continue;  // a stretched-out triangle: diverged state
    const Eigen::Vector3i a = cellOf(lo[f]), b = cellOf(hi[f]);
    for (int i = a.x(); i <= b.x(); ++i)
      for (int j = a.y(); j <= b.y(); ++j)
        for (int k = a.z(); k <= b.z(); ++k) entries.push_back({i, j, k, uint32_t(f)});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& p, const Entry& q) {
    return std::tie(p.i, p.j, p.k, p.tri) < std::tie(q.i, q.j, q.k, q.tri);
  });

  int64_t count = 0;
  for (size_t g = 0; g < entries.size();) {
    size_t e = g + 1;
    while (e < entries.size() && entries[e].i == entries[g].i && entries[e].j == entries[g].j && entries[e].k == entries[g].k)
      ++e;
    for (size_t p = g; p < e; ++p)
      for (size_t q = p + 1; q < e; ++q) {
        const uint32_t a = entries[p].tri, b = entries[q].tri;
        if ((lo[a].array() > hi[b].array()).any() || (lo[b].array() > hi[a].array()).any()) continue;
        // Test each pair once: in the first cell both boxes share.
        const Eigen::Vector3i first = cellOf(lo[a].cwiseMax(lo[b]));
        if (first.x() != entries[g].i || first.y() != entries[g].j || first.z() != entries[g].k) continue;
        bool adjacent = false;  // sharing a vertex: touching by construction, not an intersection
        for (uint32_t u : tris[a])
          for (uint32_t v : tris[b]) adjacent |= u == v;
        if (adjacent) continue;
        const auto& s = tris[a];
        const auto& t = tris[b];
        const std::array<Vec3d, 3> da = {x[s[0]].cast<double>(), x[s[1]].cast<double>(), x[s[2]].cast<double>()};
        const std::array<Vec3d, 3> db = {x[t[0]].cast<double>(), x[t[1]].cast<double>(), x[t[2]].cast<double>()};
        count += trianglesIntersect(da, db);
      }
    g = e;
  }
  return count;
}

}  // namespace crease
