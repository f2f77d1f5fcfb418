#include "systems/self_collision_system.hpp"

#include <algorithm>
#include <cmath>

namespace crease {
namespace {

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

// A closest point strictly inside the face, not on an edge or a corner.
bool insideFace(const std::array<float, 3>& q) { return q[0] > 0.0f && q[1] > 0.0f && q[2] > 0.0f; }

// Parameters s, t of the closest points a0 + s (a1 - a0) and b0 + t (b1 - b0) of two segments
// (Ericson, "Real-Time Collision Detection", 5.1.9), each in [0, 1]; false for a segment of
// no length.
bool closestPointsOfSegments(const Vec3f& a0, const Vec3f& a1, const Vec3f& b0, const Vec3f& b1, float& s, float& t) {
  const Vec3f d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const float a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  if (!(a > 0.0f) || !(e > 0.0f)) return false;
  const float c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  s = denom > 0.0f ? std::clamp((b * f - c * e) / denom, 0.0f, 1.0f) : 0.0f;
  t = (b * s + f) / e;
  if (t < 0.0f) {
    t = 0.0f, s = std::clamp(-c / a, 0.0f, 1.0f);
  } else if (t > 1.0f) {
    t = 1.0f, s = std::clamp((b - c) / a, 0.0f, 1.0f);
  }
  return true;
}

// Edges closer than this to parallel (sin^2 of their angle) get no edge-edge contact: their
// cross product, the contact's normal, is noise, and the vertex-triangle pairs of two
// stacked layers already hold them.
constexpr float kMinEdgeSin2 = 1e-3f;

// A spatial hash (Teschner et al. 2003) of primitives' boxes in a power-of-two table,
// bucketed by a counting sort; a bucket shared by two cells only adds candidates.
class SweptHash {
 public:
  SweptHash(std::vector<Vec3f> lo, std::vector<Vec3f> hi, float cell) : lo_(std::move(lo)), hi_(std::move(hi)), cell_(cell) {
    size_t size = 1;
    while (size < 2 * lo_.size()) size <<= 1;
    mask_ = uint32_t(size - 1);
    start_.assign(size + 1, 0);
    for (uint32_t f = 0; f < lo_.size(); ++f) forCells(lo_[f], hi_[f], [&](uint32_t b) { ++start_[b + 1]; });
    for (size_t b = 0; b < size; ++b) start_[b + 1] += start_[b];
    items_.resize(start_.back());
    std::vector<size_t> cursor(start_.begin(), start_.end() - 1);
    for (uint32_t f = 0; f < lo_.size(); ++f) forCells(lo_[f], hi_[f], [&](uint32_t b) { items_[cursor[b]++] = f; });
  }
  // Primitives whose box overlaps [lo, hi], sorted, each once.
  void query(const Vec3f& lo, const Vec3f& hi, std::vector<uint32_t>& out) const {
    out.clear();
    forCells(lo, hi, [&](uint32_t b) {
      for (size_t k = start_[b]; k < start_[b + 1]; ++k) {
        const uint32_t f = items_[k];
        if ((lo.array() <= hi_[f].array()).all() && (hi.array() >= lo_[f].array()).all()) out.push_back(f);
      }
    });
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

 private:
  // A box over more cells than this (a triangle a hundred times the mean size, or one that
  // moved absurdly far in one substep: a diverging state) is left out rather than looped over.
  static constexpr int64_t kMaxCells = 1 << 14;
  template <class F>
  void forCells(const Vec3f& lo, const Vec3f& hi, F&& visit) const {
    if (!lo.allFinite() || !hi.allFinite()) return;
    const Eigen::Array3f a = (lo / cell_).array().floor(), b = (hi / cell_).array().floor();
    if (!((a.abs() < 1e15f).all() && (b.abs() < 1e15f).all())) return;  // cell indices must fit int64
    if (((b - a + 1).prod()) > float(kMaxCells)) return;
    for (int64_t i = int64_t(a.x()); i <= int64_t(b.x()); ++i)
      for (int64_t j = int64_t(a.y()); j <= int64_t(b.y()); ++j)
        for (int64_t k = int64_t(a.z()); k <= int64_t(b.z()); ++k)
          visit(uint32_t((uint64_t(i) * 92837111u) ^ (uint64_t(j) * 689287499u) ^ (uint64_t(k) * 283923481u)) & mask_);
  }
  std::vector<Vec3f> lo_, hi_;
  float cell_;
  uint32_t mask_ = 0;
  std::vector<size_t> start_;
  std::vector<uint32_t> items_;
};

}  // namespace

bool SelfCollisionMesh::adjacent(uint32_t a, uint32_t b) const {
  const auto first = neighbours.begin() + neighbourStart[a - begin], last = neighbours.begin() + neighbourStart[a - begin + 1];
  return std::binary_search(first, last, b);
}

SelfCollisionMesh buildSelfCollisionMesh(std::span<const std::array<uint32_t, 3>> localTriangles, uint32_t begin,
                                         uint32_t count) {
  SelfCollisionMesh m;
  m.begin = begin, m.end = begin + count;
  std::vector<std::vector<uint32_t>> lists(count);
  for (const auto& t : localTriangles) {
    m.triangles.push_back({begin + t[0], begin + t[1], begin + t[2]});
    for (int k = 0; k < 3; ++k) {
      lists[t[k]].push_back(begin + t[(k + 1) % 3]);
      lists[t[k]].push_back(begin + t[(k + 2) % 3]);
    }
  }
  m.neighbourStart.push_back(0);
  for (uint32_t i = 0; i < count; ++i) {
    auto& l = lists[i];
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    for (uint32_t j : l)
      if (begin + i < j) m.edges.push_back({begin + i, j});  // each edge once, from its lower end
    m.neighbours.insert(m.neighbours.end(), l.begin(), l.end());
    m.neighbourStart.push_back(uint32_t(m.neighbours.size()));
  }
  return m;
}

void findSelfContacts(const ParticleStore& ps, const SelfCollisionMesh& mesh, float thickness, float friction, float h,
                      bool edgeEdge, std::vector<SelfContact>& contacts) {
  if (mesh.triangles.empty()) return;
  auto moved = [&](uint32_t i) { return (Vec3f(ps.p(i)) - ps.position[i]).norm(); };
  auto sweptBox = [&](auto const& ids, Vec3f& lo, Vec3f& hi, float grow) {
    lo = hi = ps.position[ids[0]];
    for (uint32_t i : ids) {
      lo = lo.cwiseMin(ps.position[i]).cwiseMin(Vec3f(ps.p(i)));
      hi = hi.cwiseMax(ps.position[i]).cwiseMax(Vec3f(ps.p(i)));
    }
    lo.array() -= grow, hi.array() += grow;
  };
  std::vector<uint32_t> candidates;
  std::vector<Vec3f> lo(mesh.triangles.size()), hi(mesh.triangles.size());
  for (size_t f = 0; f < lo.size(); ++f) sweptBox(mesh.triangles[f], lo[f], hi[f], thickness);
  // Cells of twice the mean edge, or of the mean swept box when the sheet moves farther than
  // that in a substep (a huge time step): a box then still spans a few cells, not thousands.
  double edgeSum = 0, boxSum = 0;
  for (const auto& e : mesh.edges) edgeSum += double((ps.position[e[0]] - ps.position[e[1]]).norm());
  for (size_t f = 0; f < lo.size(); ++f) boxSum += double((hi[f] - lo[f]).maxCoeff());
  const float cell = std::max({2.0f * float(edgeSum / double(mesh.edges.size())), 2.0f * thickness,
                               float(boxSum / double(lo.size()))});
  if (!std::isfinite(cell) || !(cell > 0.0f)) return;

  // Vertex-triangle pairs.
  {
    const SweptHash hash(std::move(lo), std::move(hi), cell);
    for (uint32_t v = mesh.begin; v < mesh.end; ++v) {
      Vec3f vlo, vhi;
      sweptBox(std::array<uint32_t, 1>{v}, vlo, vhi, 0.0f);
      hash.query(vlo, vhi, candidates);
      const Vec3f x = ps.position[v];
      for (uint32_t f : candidates) {
        const auto& t = mesh.triangles[f];
        if (t[0] == v || t[1] == v || t[2] == v) continue;
        if (mesh.adjacent(v, t[0]) || mesh.adjacent(v, t[1]) || mesh.adjacent(v, t[2])) continue;
        // A pinned or driven vertex is not pushed, but it pushes the triangle: skipping it let
        // the seed's handle-held corner pass through the layer dragged past it.
        if (ps.inverseMass(v) == 0.0f && ps.inverseMass(t[0]) == 0.0f && ps.inverseMass(t[1]) == 0.0f &&
            ps.inverseMass(t[2]) == 0.0f)
          continue;
        const Vec3f a = ps.position[t[0]], b = ps.position[t[1]], c = ps.position[t[2]];
        const Vec3f n = (b - a).cross(c - a);
        if (!(n.squaredNorm() > 0.0f)) continue;
        const float reach = thickness + moved(v) + std::max({moved(t[0]), moved(t[1]), moved(t[2])});
        const std::array<float, 3> w = closestPointOnTriangle(x, a, b, c);
        const Vec3f gap = x - (w[0] * a + w[1] * b + w[2] * c);
        const float distance = gap.norm();
        if (!(distance <= reach)) continue;  // also drops a NaN from a degenerate triangle
        // The side of the triangle's plane the vertex starts on; one on the plane comes from
        // where it moves away from.
        const float side = n.dot(gap) != 0.0f ? (n.dot(gap) > 0 ? 1.0f : -1.0f) : (n.dot(Vec3f(ps.p(v)) - x) <= 0 ? 1.0f : -1.0f);
        // A pair that starts closer than t_c separates at kMaxSeparationSpeed at most: all at
        // once it would leave at (t_c - d) / h, energy the scene never had (a bending-only
        // sheet squeezed in its plane reached 9 m/s in the random scenes). Slower than 0.2 m/s
        // and the seed's pressed corner stays tangled after its handles let go (5 cm/s left
        // two edges 27% stretched there). The speed is along the face's normal: beside the
        // triangle, the distance to its edge grows by the height's share of it (at least: the
        // distance is convex), so the vertex is not also pushed sideways. A vertex in the
        // triangle's plane has no share: it keeps the distance it starts with.
        const Vec3f faceNormal = side * n.normalized();
        const float heightShare = distance > 0.0f ? faceNormal.dot(gap) / distance : 1.0f;
        const float target = std::min(thickness, distance + kMaxSeparationSpeed * h * heightShare);
        contacts.push_back({{v, t[0], t[1], t[2]}, faceNormal, target, friction, insideFace(w)});
      }
    }
  }
  if (!edgeEdge) return;

  // Edge-edge pairs: two edges whose closest points at the substep's start lie inside both
  // (at an end, the vertex-triangle pairs hold them), kept t_c apart along the normal of both,
  // on the side they start on. The same skips as above: neighbouring vertices, all pinned.
  std::vector<Vec3f> elo(mesh.edges.size()), ehi(mesh.edges.size());
  for (size_t e = 0; e < elo.size(); ++e) sweptBox(mesh.edges[e], elo[e], ehi[e], thickness);
  const SweptHash hash(std::move(elo), std::move(ehi), cell);
  for (uint32_t e = 0; e < mesh.edges.size(); ++e) {
    const auto [a0, a1] = mesh.edges[e];
    Vec3f qlo, qhi;
    sweptBox(mesh.edges[e], qlo, qhi, 0.0f);
    hash.query(qlo, qhi, candidates);
    for (uint32_t f : candidates) {
      if (f <= e) continue;  // each pair once: boxes overlap both ways
      const auto [b0, b1] = mesh.edges[f];
      if (a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1) continue;
      if (mesh.adjacent(a0, b0) || mesh.adjacent(a0, b1) || mesh.adjacent(a1, b0) || mesh.adjacent(a1, b1)) continue;
      if (ps.inverseMass(a0) == 0.0f && ps.inverseMass(a1) == 0.0f && ps.inverseMass(b0) == 0.0f &&
          ps.inverseMass(b1) == 0.0f)
        continue;
      const Vec3f xa0 = ps.position[a0], xa1 = ps.position[a1], xb0 = ps.position[b0], xb1 = ps.position[b1];
      float sa = 0, tb = 0;
      if (!closestPointsOfSegments(xa0, xa1, xb0, xb1, sa, tb)) continue;
      if (!(sa > 0.0f && sa < 1.0f && tb > 0.0f && tb < 1.0f)) continue;
      const Vec3f da = xa1 - xa0, db = xb1 - xb0, across = da.cross(db);
      if (!(across.squaredNorm() > kMinEdgeSin2 * da.squaredNorm() * db.squaredNorm())) continue;
      const Vec3f gap = (xa0 + sa * da) - (xb0 + tb * db);
      const float reach = thickness + std::max(moved(a0), moved(a1)) + std::max(moved(b0), moved(b1));
      if (!(gap.norm() <= reach)) continue;
      Vec3f n = across.normalized();
      float height = n.dot(gap);
      if (height == 0.0f) {  // crossing at the start: the side they come from, as above
        const auto motion = [&](uint32_t i) { return Vec3f(Vec3f(ps.p(i)) - ps.position[i]); };
        const Vec3f relative = (1 - sa) * motion(a0) + sa * motion(a1) - (1 - tb) * motion(b0) - tb * motion(b1);
        if (n.dot(relative) > 0.0f) n = -n;
      } else if (height < 0.0f) {
        n = -n, height = -height;
      }
      contacts.push_back({{a0, a1, b0, b1}, n, std::min(thickness, height + kMaxSeparationSpeed * h), friction, false, true});
    }
  }
}

namespace {

// A contact's constraint now: its weights on the four particles (summing to zero), the
// direction it pushes, and its violation (negative: too close); false where it does not act.
struct ContactGeometry {
  std::array<float, 4> weights;
  Vec3f normal;
  float violation;
};

bool vertexTriangleGeometry(const ParticleStore& ps, const SelfContact& c, ContactGeometry& g) {
  const Vec3f v = ps.p(c.particles[0]), a = ps.p(c.particles[1]), b = ps.p(c.particles[2]), t = ps.p(c.particles[3]);
  // A triangle flattened by the solve has no closest point to speak of (its barycentrics
  // blow up); the next substep takes it up again.
  if (!((b - a).cross(t - a).squaredNorm() > 1e-12f * (b - a).squaredNorm() * (t - a).squaredNorm())) return false;
  // The closest point anew at every projection, the rules the header gives. The height is
  // along the start's face normal: a normal taken now would be tilted by the contacts just
  // solved, and push sideways.
  const std::array<float, 3> q = closestPointOnTriangle(v, a, b, t);
  g.weights = {1.0f, -q[0], -q[1], -q[2]};
  const Vec3f gap = v - (q[0] * a + q[1] * b + q[2] * t);
  const float height = c.faceNormal.dot(gap), distance = gap.norm();
  const bool onItsSide = height > 0.0f && distance > 0.0f;
  const bool overFace = insideFace(q) || (c.startsOverFace && !onItsSide);
  if (!overFace && !onItsSide) return false;
  g.normal = overFace ? c.faceNormal : Vec3f(gap / distance);
  g.violation = (overFace ? height : distance) - c.thickness;
  return true;
}

// Two edges: their closest points anew, pushed apart along the start's normal while both
// lie inside their edges (past an end, the vertex-triangle pairs take over).
bool edgeEdgeGeometry(const ParticleStore& ps, const SelfContact& c, ContactGeometry& g) {
  const Vec3f a0 = ps.p(c.particles[0]), a1 = ps.p(c.particles[1]), b0 = ps.p(c.particles[2]), b1 = ps.p(c.particles[3]);
  float s = 0, t = 0;
  if (!closestPointsOfSegments(a0, a1, b0, b1, s, t) || !(s > 0.0f && s < 1.0f && t > 0.0f && t < 1.0f)) return false;
  g.weights = {1.0f - s, s, t - 1.0f, -t};
  g.normal = c.faceNormal;
  g.violation = c.faceNormal.dot((a0 + s * (a1 - a0)) - (b0 + t * (b1 - b0))) - c.thickness;
  return true;
}

}  // namespace

bool solveSelfContact(ParticleStore& ps, SelfContact& c) {
  ContactGeometry g;
  if (!(c.edgeEdge ? edgeEdgeGeometry(ps, c, g) : vertexTriangleGeometry(ps, c, g))) return false;
  const std::array<float, 4>& weights = g.weights;
  const Vec3f& normal = g.normal;
  // Moves the contact's particles so their weighted sum (the vertex relative to its point on
  // the triangle) changes by `relative`.
  auto shift = [&](float denom, const Vec3f& relative) {
    for (int k = 0; k < 4; ++k) {
      const float w = ps.inverseMass(c.particles[k]);
      if (w != 0.0f) ps.p(c.particles[k]) += (w * weights[k] / denom) * relative;
    }
  };
  float denom = 0.0f;
  for (int k = 0; k < 4; ++k) denom += weights[k] * weights[k] * ps.inverseMass(c.particles[k]);
  if (!(denom > 0.0f)) return false;
  const float violation = g.violation;
  bool moved = false;
  if (violation < 0.0f) {
    shift(denom, -violation * normal);
    c.normalShift -= violation;
    moved = true;
  }
  if (c.normalShift <= 0.0f || c.friction == 0.0f) return moved;
  Vec3f slip = Vec3f::Zero();  // relative motion over the substep
  for (int k = 0; k < 4; ++k) slip += weights[k] * (Vec3f(ps.p(c.particles[k])) - ps.position[c.particles[k]]);
  // The total so far, in the tangent plane of the normal now (a contact that moved from the
  // face to an edge turned its normal): friction never pushes along the normal.
  c.frictionShift -= normal.dot(c.frictionShift) * normal;
  const Vec3f free = slip - normal.dot(slip) * normal - c.frictionShift;
  const float length = free.norm();
  const float limit = c.friction * c.normalShift;
  const Vec3f total = length <= limit ? Vec3f(-free) : Vec3f(-free * (limit / length));
  shift(denom, total - c.frictionShift);
  c.frictionShift = total;
  return true;
}

void solveSelfContacts(ParticleStore& ps, std::vector<SelfContact>& contacts) {
  for (SelfContact& c : contacts) solveSelfContact(ps, c);
}

}  // namespace crease
