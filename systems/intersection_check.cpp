#include "systems/intersection_check.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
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
  std::vector<Vec3d> lo(n), hi(n);
  double extent = 0;
  for (size_t f = 0; f < n; ++f) {
    const Vec3d a = x[tris[f][0]].cast<double>(), b = x[tris[f][1]].cast<double>(), c = x[tris[f][2]].cast<double>();
    lo[f] = a.cwiseMin(b).cwiseMin(c);
    hi[f] = a.cwiseMax(b).cwiseMax(c);
    extent += (hi[f] - lo[f]).maxCoeff();
  }
  const double cell = std::max(2.0 * extent / double(n), 1e-9);
  auto cellOf = [&](double v) { return int64_t(std::floor(v / cell)); };
  auto key = [](int64_t i, int64_t j, int64_t k) {
    return uint64_t(i * 73856093) ^ uint64_t(j * 19349663) ^ uint64_t(k * 83492791);
  };
  std::unordered_map<uint64_t, std::vector<uint32_t>> grid;
  grid.reserve(n * 2);
  for (size_t f = 0; f < n; ++f)
    for (int64_t i = cellOf(lo[f].x()); i <= cellOf(hi[f].x()); ++i)
      for (int64_t j = cellOf(lo[f].y()); j <= cellOf(hi[f].y()); ++j)
        for (int64_t k = cellOf(lo[f].z()); k <= cellOf(hi[f].z()); ++k) grid[key(i, j, k)].push_back(uint32_t(f));

  std::vector<uint64_t> pairs;
  for (const auto& [cellKey, list] : grid)
    for (size_t p = 0; p < list.size(); ++p)
      for (size_t q = p + 1; q < list.size(); ++q) {
        const uint32_t a = std::min(list[p], list[q]), b = std::max(list[p], list[q]);
        if ((lo[a].array() > hi[b].array()).any() || (lo[b].array() > hi[a].array()).any()) continue;
        pairs.push_back((uint64_t(a) << 32) | b);
      }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());

  int64_t count = 0;
  for (uint64_t pr : pairs) {
    const auto& s = tris[pr >> 32];
    const auto& t = tris[pr & 0xffffffffu];
    bool adjacent = false;  // sharing a vertex: touching by construction, not an intersection
    for (uint32_t u : s)
      for (uint32_t v : t) adjacent |= u == v;
    if (adjacent) continue;
    const std::array<Vec3d, 3> a = {x[s[0]].cast<double>(), x[s[1]].cast<double>(), x[s[2]].cast<double>()};
    const std::array<Vec3d, 3> b = {x[t[0]].cast<double>(), x[t[1]].cast<double>(), x[t[2]].cast<double>()};
    count += trianglesIntersect(a, b);
  }
  return count;
}

}  // namespace crease
