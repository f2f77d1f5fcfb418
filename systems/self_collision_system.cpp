#include "systems/self_collision_system.hpp"

#include <algorithm>
#include <cmath>

namespace crease {
namespace {

// Spatial hash of cells (Teschner et al. 2003) into a power-of-two table; two cells that
// share a bucket only add candidates, never lose one.
uint32_t bucketOf(int64_t i, int64_t j, int64_t k, uint32_t mask) {
  return uint32_t((uint64_t(i) * 92837111u) ^ (uint64_t(j) * 689287499u) ^ (uint64_t(k) * 283923481u)) & mask;
}

// Barycentric coordinates of the point of triangle (a, b, c) closest to p (Ericson,
// "Real-Time Collision Detection", 5.1.5): they sum to one and lie in [0, 1].
std::array<float, 3> closestPointOnTriangle(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  const Vec3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const float u = d1 / (d1 - d3);
    return {1 - u, u, 0};
  }
  const Vec3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const float u = d2 / (d2 - d6);
    return {1 - u, 0, u};
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const float u = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - u, u};
  }
  const float denom = 1 / (va + vb + vc);
  const float v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

}  // namespace

bool VertexNeighbours::adjacent(uint32_t a, uint32_t b) const {
  const auto first = list.begin() + start[a - begin], last = list.begin() + start[a - begin + 1];
  return std::binary_search(first, last, b);
}

VertexNeighbours buildVertexNeighbours(std::span<const std::array<uint32_t, 3>> triangles, uint32_t begin, uint32_t end) {
  VertexNeighbours n;
  n.begin = begin;
  std::vector<std::vector<uint32_t>> lists(end - begin);
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k) {
      lists[t[k] - begin].push_back(t[(k + 1) % 3]);
      lists[t[k] - begin].push_back(t[(k + 2) % 3]);
    }
  n.start.push_back(0);
  for (auto& l : lists) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    n.list.insert(n.list.end(), l.begin(), l.end());
    n.start.push_back(uint32_t(n.list.size()));
  }
  return n;
}

void findSelfContacts(const ParticleStore& ps, std::span<const std::array<uint32_t, 3>> triangles,
                      const VertexNeighbours& neighbours, uint32_t particleBegin, uint32_t particleEnd, float thickness,
                      std::vector<SelfContact>& contacts) {
  if (triangles.empty()) return;
  // Swept boxes (start and predicted positions), triangles' grown by the thickness.
  auto sweptBox = [&](uint32_t i, Vec3f& lo, Vec3f& hi) {
    lo = ps.position[i].cwiseMin(Vec3f(ps.p(i)));
    hi = ps.position[i].cwiseMax(Vec3f(ps.p(i)));
  };
  double extent = 0;
  for (const auto& t : triangles) extent += double((ps.position[t[0]] - ps.position[t[1]]).norm());
  const float cell = std::max(2.0f * float(extent / double(triangles.size())), 2.0f * thickness);
  if (!std::isfinite(cell) || !(cell > 0.0f)) return;
  auto cellOf = [&](float v) { return int64_t(std::floor(v / cell)); };
  uint32_t tableSize = 1;
  while (tableSize < 2 * triangles.size()) tableSize <<= 1;
  const uint32_t mask = tableSize - 1;

  // Counting sort of (bucket, triangle): one pass to count, one to place, in triangle order.
  std::vector<Vec3f> lo(triangles.size()), hi(triangles.size());
  std::vector<uint8_t> valid(triangles.size());
  for (uint32_t f = 0; f < triangles.size(); ++f) {
    Vec3f l, h;
    sweptBox(triangles[f][0], lo[f], hi[f]);
    for (int k = 1; k < 3; ++k) {
      sweptBox(triangles[f][k], l, h);
      lo[f] = lo[f].cwiseMin(l), hi[f] = hi[f].cwiseMax(h);
    }
    lo[f].array() -= thickness, hi[f].array() += thickness;
    valid[f] = lo[f].allFinite() && hi[f].allFinite() && (hi[f] - lo[f]).maxCoeff() < 1e3f * cell;
  }
  std::vector<uint32_t> start(tableSize + 1, 0);
  // A box over more cells than this has moved absurdly far in one substep (a diverging
  // state): it is left out rather than looped over.
  constexpr int64_t kMaxCells = 512;
  auto forCells = [&](const Vec3f& l, const Vec3f& h, auto&& visit) {
    const int64_t cells = (cellOf(h.x()) - cellOf(l.x()) + 1) * (cellOf(h.y()) - cellOf(l.y()) + 1) * (cellOf(h.z()) - cellOf(l.z()) + 1);
    if (cells > kMaxCells) return;
    for (int64_t i = cellOf(l.x()); i <= cellOf(h.x()); ++i)
      for (int64_t j = cellOf(l.y()); j <= cellOf(h.y()); ++j)
        for (int64_t k = cellOf(l.z()); k <= cellOf(h.z()); ++k) visit(bucketOf(i, j, k, mask));
  };
  for (uint32_t f = 0; f < triangles.size(); ++f)
    if (valid[f]) forCells(lo[f], hi[f], [&](uint32_t b) { ++start[b + 1]; });
  for (uint32_t b = 0; b < tableSize; ++b) start[b + 1] += start[b];
  std::vector<uint32_t> bucketed(start.back());
  std::vector<uint32_t> cursor(start.begin(), start.end() - 1);
  for (uint32_t f = 0; f < triangles.size(); ++f)
    if (valid[f]) forCells(lo[f], hi[f], [&](uint32_t b) { bucketed[cursor[b]++] = f; });

  std::vector<uint32_t> candidates;
  for (uint32_t v = particleBegin; v < particleEnd; ++v) {
    if (ps.inverseMass(v) == 0.0f) continue;  // a pinned or driven vertex is not pushed
    Vec3f vlo, vhi;
    sweptBox(v, vlo, vhi);
    if (!vlo.allFinite() || !vhi.allFinite()) continue;
    candidates.clear();
    forCells(vlo, vhi, [&](uint32_t b) {
      for (uint32_t k = start[b]; k < start[b + 1]; ++k) {
        const uint32_t f = bucketed[k];
        if ((vlo.array() <= hi[f].array()).all() && (vhi.array() >= lo[f].array()).all()) candidates.push_back(f);
      }
    });
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());

    const Vec3f x = ps.position[v], p = ps.p(v);
    for (uint32_t f : candidates) {
      const auto& t = triangles[f];
      if (t[0] == v || t[1] == v || t[2] == v) continue;
      if (neighbours.adjacent(v, t[0]) || neighbours.adjacent(v, t[1]) || neighbours.adjacent(v, t[2])) continue;
      const Vec3f a = ps.position[t[0]], b = ps.position[t[1]], c = ps.position[t[2]];
      const Vec3f n = (b - a).cross(c - a);
      if (!(n.squaredNorm() > 0.0f)) continue;
      const float moved = std::max({(Vec3f(ps.p(t[0])) - a).norm(), (Vec3f(ps.p(t[1])) - b).norm(),
                                    (Vec3f(ps.p(t[2])) - c).norm()});
      const float reach = thickness + (p - x).norm() + moved;
      const std::array<float, 3> w = closestPointOnTriangle(x, a, b, c);
      const Vec3f q = w[0] * a + w[1] * b + w[2] * c;
      const Vec3f gap = x - q;
      const float distance = gap.norm();
      if (distance > reach) continue;
      // Push along the line from the closest point (conserves linear and angular momentum);
      // a vertex on the surface takes the triangle's normal, on the side it is heading from.
      const float side = n.dot(gap) != 0.0f ? (n.dot(gap) > 0 ? 1.0f : -1.0f) : (n.dot(p - x) <= 0 ? 1.0f : -1.0f);
      const Vec3f direction = distance > 1e-3f * thickness ? Vec3f(gap / distance) : Vec3f(side * n.normalized());
      contacts.push_back({v, t, direction, w, thickness});
    }
  }
}

void solveSelfContacts(ParticleStore& ps, const std::vector<SelfContact>& contacts) {
  for (const SelfContact& c : contacts) {
    const Vec3f surface = c.bary[0] * ps.p(c.triangle[0]) + c.bary[1] * ps.p(c.triangle[1]) + c.bary[2] * ps.p(c.triangle[2]);
    const float violation = c.normal.dot(Vec3f(ps.p(c.vertex)) - surface) - c.thickness;
    if (violation >= 0.0f) continue;
    const float wv = ps.inverseMass(c.vertex);
    const float w0 = ps.inverseMass(c.triangle[0]), w1 = ps.inverseMass(c.triangle[1]), w2 = ps.inverseMass(c.triangle[2]);
    const float denom = wv + c.bary[0] * c.bary[0] * w0 + c.bary[1] * c.bary[1] * w1 + c.bary[2] * c.bary[2] * w2;
    if (!(denom > 0.0f)) continue;
    const float dl = -violation / denom;
    ps.p(c.vertex) += (wv * dl) * c.normal;
    for (int k = 0; k < 3; ++k) ps.p(c.triangle[k]) -= (ps.inverseMass(c.triangle[k]) * c.bary[k] * dl) * c.normal;
  }
}

}  // namespace crease
