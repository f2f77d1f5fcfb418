#include "systems/collider_system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace crease {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr uint32_t kLeafTriangles = 4;

Vec3f closestOnSegment(const Vec3f& p, const Vec3f& a, const Vec3f& b) {
  const Vec3f ab = b - a;
  const float l2 = ab.squaredNorm();
  const float t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0f, 1.0f) : 0.0f;
  return a + t * ab;
}

// Closest point to p on triangle abc (Ericson, Real-Time Collision Detection 5.1.5); *inside
// says whether it lies inside the triangle rather than on an edge or a corner.
Vec3f closestOnTriangle(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c, bool* inside) {
  *inside = false;
  const Vec3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const float denom = 1.0f / (va + vb + vc);
  *inside = true;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// The earliest t in [0, 1] at which s + t d is on the sphere (c, r), from outside; or infinity.
float sphereEntry(const Vec3f& s, const Vec3f& d, const Vec3f& c, float r) {
  const Vec3f w = s - c;
  const float a = d.squaredNorm(), b = w.dot(d), cc = w.squaredNorm() - r * r;
  if (a == 0 || b >= 0) return kInf;  // still, or moving away
  const float disc = b * b - a * cc;
  if (disc < 0) return kInf;
  const float t = (-b - std::sqrt(disc)) / a;
  return t >= 0 && t <= 1 ? t : kInf;
}

// The same for the capsule's side: the cylinder of radius r about a-b, between its ends.
float cylinderEntry(const Vec3f& s, const Vec3f& d, const Vec3f& a, const Vec3f& b, float r) {
  const Vec3f axis = b - a;
  const float length = axis.norm();
  if (length == 0) return kInf;
  const Vec3f u = axis / length, w = s - a;
  const Vec3f wp = w - w.dot(u) * u, dp = d - d.dot(u) * u;
  const float qa = dp.squaredNorm(), qb = wp.dot(dp), qc = wp.squaredNorm() - r * r;
  if (qa == 0 || qb >= 0) return kInf;
  const float disc = qb * qb - qa * qc;
  if (disc < 0) return kInf;
  const float t = (-qb - std::sqrt(disc)) / qa;
  if (!(t >= 0 && t <= 1)) return kInf;
  const float along = (w + t * d).dot(u);
  return along >= 0 && along <= length ? t : kInf;
}

Vec3f unitOr(const Vec3f& v, const Vec3f& fallback) {
  const float n = v.norm();
  return n > 0 ? Vec3f(v / n) : fallback;
}

float boxDistance2(const Vec3f& p, const Vec3f& lo, const Vec3f& hi) {
  const Vec3f d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0f);
  return d.squaredNorm();
}

// Calls visit(triangle) for every triangle in the leaves whose bounds enter(lo, hi) accepts
// (depth first; median splits keep the tree under 32 levels deep, so 64 slots suffice).
template <class Enter, class Visit>
void forTriangles(const MeshBvh& m, Enter&& enter, Visit&& visit) {
  uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const MeshBvh::Node& node = m.nodes[stack[--top]];
    if (!enter(node.lo, node.hi)) continue;
    if (node.count == 0) {
      stack[top++] = node.first;
      stack[top++] = node.first + 1;
      continue;
    }
    for (uint32_t k = node.first; k < node.first + node.count; ++k) visit(m.order[k]);
  }
}

// The nearest point of the mesh to p within sqrt(best2): its triangle, or UINT32_MAX, and
// whether the point is inside that triangle (not on an edge or a corner).
uint32_t nearestTriangle(const MeshBvh& m, const Vec3f& p, float best2, Vec3f* nearest, bool* inside) {
  uint32_t found = UINT32_MAX;
  forTriangles(
      m, [&](const Vec3f& lo, const Vec3f& hi) { return boxDistance2(p, lo, hi) < best2; },
      [&](uint32_t tri) {
        const auto& t = m.triangles[tri];
        bool in;
        const Vec3f q = closestOnTriangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]], &in);
        if (const float d2 = (p - q).squaredNorm(); d2 < best2) best2 = d2, found = tri, *nearest = q, *inside = in;
      });
  return found;
}

// The first triangle the segment s -> p crosses from its outside to its inside, or UINT32_MAX.
uint32_t firstCrossing(const MeshBvh& m, const Vec3f& s, const Vec3f& p) {
  const Vec3f d = p - s;
  uint32_t found = UINT32_MAX;
  float best = kInf;
  forTriangles(
      m, [&](const Vec3f& lo, const Vec3f& hi) { return segmentCrossesBox(s, p, lo, hi); },
      [&](uint32_t tri) {
        if (m.normals[tri].dot(d) >= 0) return;  // moving out of, or along, its plane
        const auto& corners = m.triangles[tri];
        const Vec3f a = m.vertices[corners[0]], e1 = m.vertices[corners[1]] - a, e2 = m.vertices[corners[2]] - a;
        // Moller-Trumbore: s + t d = a + u e1 + v e2.
        const Vec3f h = d.cross(e2);
        const float det = e1.dot(h);
        if (det == 0) return;
        const float inv = 1.0f / det;
        const Vec3f w = s - a;
        const float u = inv * w.dot(h);
        if (u < 0 || u > 1) return;
        const Vec3f q = w.cross(e1);
        const float v = inv * d.dot(q);
        if (v < 0 || u + v > 1) return;
        const float t = inv * e2.dot(q);
        if (t >= 0 && t <= 1 && t < best) best = t, found = tri;
      });
  return found;
}

}  // namespace

MeshBvh::MeshBvh(std::vector<Vec3f> v, std::vector<std::array<uint32_t, 3>> t)
    : vertices(std::move(v)), triangles(std::move(t)) {
  const size_t n = triangles.size();
  std::vector<Vec3f> centroid(n);
  normals.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const Vec3f a = vertices[triangles[k][0]], b = vertices[triangles[k][1]], c = vertices[triangles[k][2]];
    centroid[k] = (a + b + c) / 3.0f;
    normals[k] = (b - a).cross(c - a).normalized();
  }
  order.resize(n);
  for (uint32_t k = 0; k < n; ++k) order[k] = k;
  // Median splits along the longest side of the centroids' bounds; children are made in pairs.
  struct Todo {
    uint32_t node, first, count;
  };
  const Node empty{Vec3f::Zero(), Vec3f::Zero(), 0, 0};
  nodes.push_back(empty);
  std::vector<Todo> todo{{0, 0, uint32_t(n)}};
  while (!todo.empty()) {
    const Todo job = todo.back();
    todo.pop_back();
    Vec3f lo = Vec3f::Constant(kInf), hi = Vec3f::Constant(-kInf), clo = lo, chi = hi;
    for (uint32_t k = job.first; k < job.first + job.count; ++k) {
      for (uint32_t i : triangles[order[k]]) lo = lo.cwiseMin(vertices[i]), hi = hi.cwiseMax(vertices[i]);
      clo = clo.cwiseMin(centroid[order[k]]), chi = chi.cwiseMax(centroid[order[k]]);
    }
    nodes[job.node].lo = lo, nodes[job.node].hi = hi;
    if (job.count <= kLeafTriangles) {
      nodes[job.node].first = job.first, nodes[job.node].count = job.count;
      continue;
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const uint32_t half = job.count / 2;
    std::nth_element(order.begin() + job.first, order.begin() + job.first + half, order.begin() + job.first + job.count,
                     [&](uint32_t x, uint32_t y) {
                       return centroid[x][axis] < centroid[y][axis] || (centroid[x][axis] == centroid[y][axis] && x < y);
                     });
    const uint32_t left = uint32_t(nodes.size());
    nodes[job.node].first = left, nodes[job.node].count = 0;
    nodes.push_back(empty), nodes.push_back(empty);
    todo.push_back({left, job.first, half});
    todo.push_back({left + 1, job.first + half, job.count - half});
  }
}

bool colliderPlane(const ColliderGeometry& g, const Vec3f& s, const Vec3f& p, float reach, float band, Vec3f* normal,
                   float* offset) {
  const Vec3f d = p - s;
  switch (g.kind) {
    case ColliderKind::kSphere: {
      const float r = g.radius + reach;
      Vec3f n;
      if ((s - g.a).squaredNorm() >= r * r) {  // started outside: the tangent plane where it entered
        const float t = sphereEntry(s, d, g.a, r);
        if (t == kInf) return false;
        n = unitOr(s + t * d - g.a, Vec3f::UnitY());
      } else {
        if ((p - g.a).squaredNorm() >= r * r) return false;
        n = unitOr(p - g.a, unitOr(s - g.a, Vec3f::UnitY()));
      }
      *normal = n, *offset = n.dot(g.a) + g.radius;
      return true;
    }
    case ColliderKind::kCapsule: {
      const float r = g.radius + reach;
      Vec3f x = p;
      const bool pInside = (p - closestOnSegment(p, g.a, g.b)).squaredNorm() < r * r;
      if ((s - closestOnSegment(s, g.a, g.b)).squaredNorm() >= r * r) {
        const float t = std::min({cylinderEntry(s, d, g.a, g.b, r), sphereEntry(s, d, g.a, r), sphereEntry(s, d, g.b, r)});
        // (A start outside by a rounding error can find no entry: then p decides, as inside.)
        if (t == kInf && !pInside) return false;
        if (t != kInf) x = s + t * d;
      } else if (!pInside) {
        return false;
      }
      const Vec3f q = closestOnSegment(x, g.a, g.b);
      const Vec3f n = unitOr(x - q, unitOr(s - closestOnSegment(s, g.a, g.b), Vec3f::UnitY()));
      *normal = n, *offset = n.dot(q) + g.radius;
      return true;
    }
    case ColliderKind::kPlane:  // a half-space: nothing passes it unseen
      if (g.b.dot(p - g.a) >= reach) return false;
      *normal = g.b, *offset = g.b.dot(g.a);
      return true;
    case ColliderKind::kMesh: {
      const MeshBvh& m = *g.mesh;
      if (const uint32_t tri = firstCrossing(m, s, p); tri != UINT32_MAX) {
        *normal = m.normals[tri], *offset = m.normals[tri].dot(m.vertices[m.triangles[tri][0]]);
        return true;
      }
      Vec3f q;
      bool inside;
      const float limit = std::max(reach, band);
      const uint32_t tri = nearestTriangle(m, p, limit * limit, &q, &inside);
      if (tri == UINT32_MAX) return false;
      const Vec3f away = p - q;
      const float dist = away.norm();
      Vec3f n = m.normals[tri];
      if (inside && n.dot(away) < 0) {  // behind a triangle: inside, down to band
        if (dist >= band) return false;
      } else {  // in front, or beside an edge or corner (an open mesh's rim is outside)
        if (dist >= reach) return false;
        if (dist > 0) n = away / dist;
      }
      *normal = n, *offset = n.dot(q);
      return true;
    }
  }
  return false;
}

float colliderDepth(const ColliderGeometry& g, const Vec3f& p, float band) {
  switch (g.kind) {
    case ColliderKind::kSphere:
      return g.radius - (p - g.a).norm();
    case ColliderKind::kCapsule:
      return g.radius - (p - closestOnSegment(p, g.a, g.b)).norm();
    case ColliderKind::kPlane:
      return -g.b.dot(p - g.a);
    case ColliderKind::kMesh: {
      Vec3f q;
      bool inside;
      const uint32_t tri = nearestTriangle(*g.mesh, p, band * band, &q, &inside);
      if (tri == UINT32_MAX) return -kInf;
      const float dist = (p - q).norm();
      return inside && g.mesh->normals[tri].dot(p - q) < 0 ? dist : -dist;
    }
  }
  return -kInf;
}

void findColliderContact(const ParticleStore& ps, uint32_t i, const ColliderGeometry& g, const ColliderState& c,
                         uint32_t body, float reach, float radius, float band, float friction,
                         std::vector<Contact>& contacts) {
  // Both ends in the collider's own frame at the substep's end.
  const Vec3f p = ps.p(i) - c.translation;
  const Vec3f s = ps.position[i] + c.displacement - c.translation;
  const float grow = std::max(reach, band);
  if ((s.cwiseMin(p).array() > g.hi.array() + grow).any() || (s.cwiseMax(p).array() < g.lo.array() - grow).any()) return;
  Vec3f n;
  float offset;
  if (!colliderPlane(g, s, p, reach, band, &n, &offset)) return;
  contacts.push_back({i, body, n, offset + n.dot(c.translation) + radius, friction, c.displacement, 0.0f, Vec3f::Zero()});
}

void findColliderContacts(const ParticleStore& ps, size_t begin, size_t end, const ColliderGeometry& g,
                          const ColliderState& c, uint32_t body, float margin, float radius, float band,
                          float friction, std::vector<Contact>& contacts) {
  for (size_t i = begin; i < end; ++i)
    if (ps.inverseMass(i) != 0.0f)
      findColliderContact(ps, uint32_t(i), g, c, body, margin + radius, radius, band, friction, contacts);
}

}  // namespace crease
