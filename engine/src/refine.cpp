// Refinement while the sheet runs (SheetDesc::refine): after a step, edges the sheet bends
// sharply across are split at their rest midpoints, so a crease can form along any line. A
// regular grid of rigid edges bends only along whole grid lines (membrane locking); Narain,
// Pfaff and O'Brien (2013) refine for the same reason, with a sizing field that grows where
// the sheet curves.
//
// A split of edge (a, b), with c and d opposite it, adds particle m at the rest midpoint and
// turns triangles (a, b, c), (b, a, d) into (a, m, c), (m, b, c), (b, m, d), (m, a, d).
//
// Cheap: no recolouring. Every constraint that gains m had both a and b before (edge a-b and
// the five stencils around it), so no two of them share a colour, and m is in no other
// coloured constraint: each keeps its colour and its slot, its other particle changed to m.
// The new constraints (an interior split's three edges and three stencils, a boundary
// split's two and one) join the overflow set, solved in order after the colours. Later
// splits too: a coloured constraint's triangles always lie inside the ones it had at the
// bake, so every constraint that gains a new particle has the bake-time vertices of the
// triangle or edge that holds it, and their bands are the same or adjacent (never run at
// once). Only what names every particle is rebuilt (the pins' bake: tethers, Jacobi's
// adjacency, serial-gs's order), and with the global step on, the whole layout.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include "engine/src/world_internal.hpp"
#include "systems/bending_kernel.hpp"

namespace crease {

namespace {

// Splits when the normal turns across an edge by more than this (radians; ARCSim's refine_angle).
constexpr float kRefineAngle = 0.3f;
// The longest-edge path of a split (Rivara) is this long at most; a longer one is skipped.
constexpr int kMaxPathLength = 32;

// A field's value for a new element, zero (Eigen's vectors are not zeroed by default).
template <class T>
T zero() {
  if constexpr (requires { T::Zero(); })
    return T::Zero();
  else
    return T{};
}

uint64_t edgeKey(uint32_t a, uint32_t b) { return uint64_t(std::min(a, b)) << 32 | std::max(a, b); }

// The side of triangle t that runs between a and b (either way), or 3.
uint32_t sideOf(const std::array<uint32_t, 3>& t, uint32_t a, uint32_t b) {
  for (uint32_t k = 0; k < 3; ++k)
    if (edgeKey(t[k], t[(k + 1) % 3]) == edgeKey(a, b)) return k;
  return 3;
}

// A split the pass chose: side `side` of triangle `triangle` (at most one per triangle).
struct Split {
  uint32_t triangle, side;
};

// A hinge whose stencil changes or is new: its slot key and a triangle side that has it.
struct Touched {
  uint64_t key;
  uint32_t triangle, side;
  bool operator<(const Touched& o) const { return key < o.key; }
};

// A half of a split hinge: a-m keeps the split hinge's slot, m-b is new; both take its fold.
struct Half {
  uint64_t key, splitKey;
  bool first;
  bool operator<(const Half& o) const { return key < o.key; }
};

// A stencil to write: its store index (-1: new), particles and the fold it carries.
struct StencilWrite {
  int64_t slot;
  std::array<uint32_t, 4> particles;
  float thetaP, damage;  // rest angle (rad) and damage of the hinge it comes from
  bool yielded;          // whether that hinge had yielded (else it starts at its rest angle)
};

// Each triangle's neighbour across side k (tri[k] -> tri[k + 1]), kNoTriangle on the boundary.
std::vector<std::array<uint32_t, 3>> triangleNeighbours(std::span<const std::array<uint32_t, 3>> triangles) {
  std::vector<std::pair<uint64_t, uint32_t>> sides;  // (edge key, face * 3 + side)
  sides.reserve(3 * triangles.size());
  for (uint32_t f = 0; f < triangles.size(); ++f)
    for (uint32_t k = 0; k < 3; ++k) sides.push_back({edgeKey(triangles[f][k], triangles[f][(k + 1) % 3]), 3 * f + k});
  std::sort(sides.begin(), sides.end());
  std::vector<std::array<uint32_t, 3>> out(triangles.size(), {kNoTriangle, kNoTriangle, kNoTriangle});
  for (size_t i = 0; i + 1 < sides.size(); ++i)
    if (sides[i].first == sides[i + 1].first) {
      const uint32_t f = sides[i].second, g = sides[i + 1].second;
      out[f / 3][f % 3] = g / 3, out[g / 3][g % 3] = f / 3;
    }
  return out;
}

// The cosine above which every neighbour's normal must lie for triangle t to ask for no split.
float flatCosine(std::span<const Vec3f> rest, const std::array<uint32_t, 3>& t) {
  // |S u| <= theta_max * l_max * sum_h l_h / (2 A): below kRefineAngle while every angle
  // across a side is under kRefineAngle / (that factor).
  const Vec3f a = rest[t[0]], b = rest[t[1]], c = rest[t[2]];
  const float l0 = (b - a).norm(), l1 = (c - b).norm(), l2 = (a - c).norm();
  const float factor = std::max({l0, l1, l2}) * (l0 + l1 + l2) / (b - a).cross(c - a).norm();
  return std::cos(std::min(float(std::numbers::pi), kRefineAngle / factor));
}

class SheetRefiner {
 public:
  SheetRefiner(WorldState& w, uint32_t k)
      : w_(w), k_(k), s_(w.sheets[k]), normal_(w.refineNormals), length_(w.refineNormalLengths) {}

  // Sizing (ARCSim's curvature term): side k of triangle t asks to be split when |S u| >
  // kRefineAngle, u its rest vector and S the triangle's shape operator from the current
  // angles across its three sides, S = sum_h theta_h l_h / (2 A) p_h p_h^T (p_h the rest
  // plane's unit normal to side h). Along a fold p . u = 0 for the fold's side, so the edges
  // that cross a fold ask (the longest-edge path may then split one along it). The angles
  // are unsigned: a saddle asks for more than ARCSim's signed operator. Most triangles are
  // flat enough to skip on three dot products (SheetRecord::flatCosine).
  std::vector<Split> choose() {
    const auto& tris = s_.triangles;
    normal_.resize(tris.size());
    length_.resize(tris.size());
    for (size_t t = 0; t < tris.size(); ++t) {
      const Vec3f a = x(tris[t][0]), b = x(tris[t][1]), c = x(tris[t][2]);
      normal_[t] = (b - a).cross(c - a);
      length_[t] = normal_[t].norm();
    }
    std::vector<std::pair<float, Touched>> candidates;  // (-size, the side): the largest first
    for (uint32_t t = 0; t < tris.size(); ++t) {
      bool flat = true;
      for (uint32_t h = 0; h < 3 && flat; ++h)
        if (const uint32_t nb = s_.neighbours[t][h]; nb != kNoTriangle)
          flat = normal_[t].dot(normal_[nb]) > s_.flatCosine[t] * length_[t] * length_[nb];
      if (flat) continue;
      const std::array<float, 3> sizes = sideSizes(t);
      for (uint32_t k = 0; k < 3; ++k)
        if (sizes[k] > 1.0f) candidates.push_back({-sizes[k], {edgeKey(tris[t][k], tris[t][(k + 1) % 3]), t, k}});
    }
    std::sort(candidates.begin(), candidates.end(), [](const auto& p, const auto& q) {
      return std::tie(p.first, p.second.key, p.second.triangle) < std::tie(q.first, q.second.key, q.second.triangle);
    });
    std::vector<Split> splits;
    if (candidates.empty()) return splits;
    used_.assign(tris.size(), 0);
    const size_t worldRoom = w_.maxParticles - std::min(w_.maxParticles, w_.particles.size());
    const size_t room = std::min<size_t>(s_.refine.maxParticles - std::min(s_.refine.maxParticles, s_.particleCount), worldRoom);
    const size_t most = std::min<size_t>(s_.refine.maxSplitsPerStep, room);
    for (const auto& [size, side] : candidates) {
      if (splits.size() >= most) break;
      Split split{side.triangle, side.side};
      if (!terminal(split)) continue;
      const auto& t = tris[split.triangle];
      const uint32_t a = t[split.side], b = t[(split.side + 1) % 3], nb = s_.neighbours[split.triangle][split.side];
      if (used_[split.triangle] || (nb != kNoTriangle && used_[nb])) continue;
      if ((rest(a) - rest(b)).norm() < 2.0f * s_.refine.minEdge) continue;
      if (!free(a) || !free(b)) continue;  // pinned or driven: its edges stay as they are
      if (insideBody(0.5f * (x(a) + x(b)))) continue;  // the triangles clip a body there: wait
      used_[split.triangle] = 1;
      if (nb != kNoTriangle) used_[nb] = 1;
      splits.push_back(split);
    }
    return splits;
  }

  // Applies the splits (their triangles all distinct): particles, triangles and their
  // neighbours, edges, stencils, masses.
  void apply(const std::vector<Split>& splits) {
    if (w_.preSplitStructure == 0) w_.preSplitStructure = structureHash(w_);
    const uint32_t first = s_.particleCount, n = uint32_t(splits.size());
    for (const Split& sp : splits)
      s_.splitLog.push_back({s_.triangles[sp.triangle][sp.side], s_.triangles[sp.triangle][(sp.side + 1) % 3]});
    s_.splitPasses.push_back(n);
    insertParticles(n);
    s_.particleCount += n;
    auto& tris = s_.triangles;
    auto& nbrs = s_.neighbours;
    ParticleStore& ps = w_.particles;
    std::vector<Touched> touched;
    std::vector<std::pair<uint64_t, std::array<uint32_t, 2>>> halved;  // (global key of a-b, a-m)
    std::vector<std::array<uint32_t, 2>> newEdges;                    // global
    // Points neighbour f's side between u and v at g (f may be the boundary).
    const auto relink = [&](uint32_t f, uint32_t u, uint32_t v, uint32_t g) {
      if (f != kNoTriangle) nbrs[f][sideOf(tris[f], u, v)] = g;
    };
    for (uint32_t i = 0; i < n; ++i) {
      const Split& sp = splits[i];
      const uint32_t m = first + i, t0 = sp.triangle, nb = nbrs[t0][sp.side], s = sp.side;
      const uint32_t a = tris[t0][s], b = tris[t0][(s + 1) % 3], c = tris[t0][(s + 2) % 3];
      const uint32_t nbc = nbrs[t0][(s + 1) % 3], nca = nbrs[t0][(s + 2) % 3];
      // The new particle: at the rest midpoint; position and velocity halfway between its ends.
      const uint32_t gm = base(m), ga = base(a), gb = base(b);
      ps.rest[gm] = 0.5f * (ps.rest[ga] + ps.rest[gb]);
      ps.position[gm] = 0.5f * (ps.position[ga] + ps.position[gb]);
      ps.velocity[gm] = 0.5f * (ps.velocity[ga] + ps.velocity[gb]);
      ps.predicted[gm] << ps.position[gm], 0.0f;  // its mass comes with the others' (relumpMasses)
      if (!s_.massScale.empty()) s_.massScale.push_back(0.5f * (s_.massScale[a] + s_.massScale[b]));
      const uint32_t t1 = uint32_t(tris.size());
      tris[t0] = {a, m, c};
      tris.push_back({m, b, c});
      nbrs.push_back({kNoTriangle, nbc, t0});
      nbrs[t0] = {kNoTriangle, t1, nca};
      relink(nbc, b, c, t1);
      halved.push_back({edgeKey(ga, gb), {ga, gm}});
      newEdges.push_back({gm, gb});
      newEdges.push_back({gm, base(c)});
      touched.insert(touched.end(), {{edgeKey(a, m), t0, 0}, {edgeKey(m, c), t0, 1}, {edgeKey(c, a), t0, 2},
                                     {edgeKey(m, b), t1, 0}, {edgeKey(b, c), t1, 1}});
      if (nb != kNoTriangle) {
        const uint32_t sn = sideOf(tris[nb], a, b), d = tris[nb][(sn + 2) % 3];
        const uint32_t nad = nbrs[nb][(sn + 1) % 3], ndb = nbrs[nb][(sn + 2) % 3];
        const uint32_t t3 = uint32_t(tris.size());
        tris[nb] = {b, m, d};
        tris.push_back({m, a, d});
        nbrs[nb] = {t1, t3, ndb};
        nbrs.push_back({t0, nad, nb});
        nbrs[t0][0] = t3, nbrs[t1][0] = nb;
        relink(nad, a, d, t3);
        newEdges.push_back({gm, base(d)});
        touched.insert(touched.end(), {{edgeKey(m, d), nb, 1}, {edgeKey(d, b), nb, 2}, {edgeKey(a, d), t3, 1}});
      }
      halves_.push_back({edgeKey(a, m), edgeKey(a, b), true});
      halves_.push_back({edgeKey(m, b), edgeKey(a, b), false});
      for (const uint32_t t : {t0, t1, nb, uint32_t(tris.size() - 1)})
        if (t != kNoTriangle) setFlatCosine(t);
    }
    if (!s_.slotOf.empty())
      for (uint32_t i = 0; i < n; ++i) s_.slotOf.push_back(first + i), s_.originalOf.push_back(first + i);
    if (s_.systems & kSystemStretch) updateEdges(halved, newEdges);
    if ((s_.systems & kSystemBend) && s_.material.bendingStiffness > 0) updateStencils(touched, first);
    relumpMasses();
    if (s_.systems & kSystemSelfCollision) s_.selfCollision = buildSelfCollisionMesh(tris, s_.particleBegin, s_.particleCount);
    // A rest midpoint keeps a flat sheet flat and its convex outline convex (a boundary split
    // adds a point on a straight side): that shape holds. Any other is analysed again.
    if (!s_.tetherShape.convex) s_.tetherShape = {};
    // What names every particle or constraint is rebuilt: tethers, Jacobi's adjacency,
    // serial-gs's order, the global step's factor, the strain cap's scratch.
    const bool jacobiOrSerial = w_.solver.method == SolverMethod::kJacobi || w_.solver.method == SolverMethod::kSerialGaussSeidel;
    if (w_.tethers.size() > 0 || jacobiOrSerial) w_.needsBake |= kBakePins;
    if (w_.solver.global != GlobalSolve::kOff) w_.needsBake |= kBakeLayout;
    w_.strainCap = {};
    w_.contacts.clear();
    w_.selfContacts.clear();
  }

 private:
  Vec3f x(uint32_t slot) const { return w_.particles.position[s_.particleBegin + slot]; }
  Vec3f rest(uint32_t slot) const { return w_.particles.rest[s_.particleBegin + slot]; }
  uint32_t base(uint32_t slot) const { return s_.particleBegin + slot; }
  bool free(uint32_t slot) const {
    const uint32_t i = base(slot);
    return !w_.pinned[i] && w_.particles.inverseMass(i) > 0;
  }
  // Whether p lies within the sheet's half thickness of a box or collider it meets (a new
  // particle there would start inside; vertices keep out of bodies, triangles may clip them).
  bool insideBody(const Vec3f& p) const {
    if (!(s_.systems & kSystemBoxCollision)) return false;
    const float radius = 0.5f * s_.material.thickness;
    for (const BoxState& box : w_.boxes)
      if (std::min((p - box.min).minCoeff(), (box.max - p).minCoeff()) > -radius) return true;
    for (size_t c = 0; c < w_.colliders.size(); ++c)
      if (colliderDepth(w_.colliderRecords[c].geometry, p - w_.colliders[c].translation, s_.meanEdgeLength) > -radius)
        return true;
    return false;
  }

  void setFlatCosine(uint32_t t) {
    const auto rests = std::span<const Vec3f>(w_.particles.rest).subspan(s_.particleBegin, s_.particleCount);
    if (s_.flatCosine.size() <= t) s_.flatCosine.resize(t + 1);
    s_.flatCosine[t] = flatCosine(rests, s_.triangles[t]);
  }

  // |S u| / kRefineAngle for each side of triangle t (0 where a plastic sheet is under yield).
  std::array<float, 3> sideSizes(uint32_t t) const {
    const auto& tri = s_.triangles[t];
    const Vec3f r[3] = {rest(tri[0]), rest(tri[1]), rest(tri[2])};
    const Vec3f planeNormal = (r[1] - r[0]).cross(r[2] - r[0]);
    const float twiceArea = planeNormal.norm();
    // S = sum_h weight_h p_h p_h^T over the sides with a neighbour (weight 0 on the boundary).
    float weight[3] = {0, 0, 0};
    Vec3f p[3];
    for (int h = 0; h < 3; ++h) {
      const Vec3f e = r[(h + 1) % 3] - r[h];
      p[h] = planeNormal.cross(e).normalized();
      if (const uint32_t nb = s_.neighbours[t][h]; nb != kNoTriangle) {
        const float theta = std::atan2(normal_[t].cross(normal_[nb]).norm(), normal_[t].dot(normal_[nb]));
        weight[h] = theta * e.norm() / twiceArea;
      }
    }
    // A plastic sheet refines only where it bends past its yield curvature (|S u| / |u| is the
    // curvature along u): a gentle curl on the way over stays coarse, a pressed fold is split.
    // (This gate binds where the yield curvature times the side's length exceeds kRefineAngle.)
    const PlasticMaterial& mat = w_.plasticMaterials[k_];
    std::array<float, 3> sizes;
    for (uint32_t side = 0; side < 3; ++side) {
      const Vec3f u = r[(side + 1) % 3] - r[side];
      Vec3f su = Vec3f::Zero();
      for (int h = 0; h < 3; ++h)
        if (s_.neighbours[t][h] != kNoTriangle) su += weight[h] * p[h].dot(u) * p[h];
      const float bend = su.norm();
      sizes[side] = mat.plasticity && bend < mat.yieldCurvature * u.norm() ? 0.0f : bend / kRefineAngle;
    }
    return sizes;
  }

  // The side of t with the longest rest length (the lowest side of equals).
  uint32_t longestSide(uint32_t t) const {
    const auto& tri = s_.triangles[t];
    uint32_t best = 0;
    float bestLength = -1;
    for (uint32_t k = 0; k < 3; ++k)
      if (const float l = (rest(tri[(k + 1) % 3]) - rest(tri[k])).squaredNorm(); l > bestLength) best = k, bestLength = l;
    return best;
  }

  // Moves the split along the longest-edge path to an edge that is the longest side of both
  // its triangles (Rivara's bisection, which keeps the angles bounded); false if too long.
  bool terminal(Split& sp) const {
    for (int step = 0; step < kMaxPathLength; ++step) {
      if (const uint32_t longest = longestSide(sp.triangle); longest != sp.side) {
        sp.side = longest;
        continue;
      }
      const uint32_t nb = s_.neighbours[sp.triangle][sp.side];
      if (nb == kNoTriangle) return true;
      const auto& tri = s_.triangles[sp.triangle];
      if (longestSide(nb) == sideOf(s_.triangles[nb], tri[sp.side], tri[(sp.side + 1) % 3])) return true;
      sp = {nb, longestSide(nb)};
    }
    return false;
  }

  // Room for n new particles at the end of the sheet's range; later sheets move up.
  void insertParticles(uint32_t n) {
    const uint32_t at = s_.particleBegin + s_.particleCount;
    ParticleStore& ps = w_.particles;
    ParticleStore::forEachField(
        [&](Field, auto& field) { field.insert(field.begin() + at, n, zero<typename std::decay_t<decltype(field)>::value_type>()); },
        ps);
    w_.pinned.insert(w_.pinned.begin() + at, n, uint8_t(0));
    if (at + n == ps.size()) return;
    const auto shift = [&](uint32_t& i) { i += i >= at ? n : 0; };
    for (auto& e : w_.edges.particles)
      for (uint32_t& i : e) shift(i);
    for (auto& q : w_.stencils.particles)
      for (uint32_t& i : q) shift(i);
    for (HandleState& h : w_.handles)
      for (uint32_t& i : h.particles) shift(i);
    for (size_t j = k_ + 1; j < w_.sheets.size(); ++j) {
      SheetRecord& later = w_.sheets[j];
      later.particleBegin += n;
      if (later.systems & kSystemSelfCollision)
        later.selfCollision = buildSelfCollisionMesh(later.triangles, later.particleBegin, later.particleCount);
    }
    w_.needsBake |= kBakePins;  // the tethers name the later sheets' particles
  }

  // Where new constraints of this sheet join a sweep's overflow set: after those of the
  // sheets before it and its own (each range keeps its constraints sheet by sheet). Before
  // the first bake, or with one pending that lays the stores out again: at the end.
  template <size_t N>
  size_t overflowSlot(SweepRanges& r, const std::vector<std::array<uint32_t, N>>& c) {
    if (w_.needsBake & kBakeLayout) return c.size();
    if (!r.hasOverflow) {  // an empty overflow range before the late set
      r.start.insert(r.start.begin() + r.overflowRange() + 1, r.start[r.overflowRange()]);
      r.hasOverflow = true;
    }
    const uint32_t end = s_.particleBegin + s_.particleCount;
    const auto first = c.begin() + r.start[r.overflowRange()], last = c.begin() + r.start[r.overflowRange() + 1];
    return size_t(std::partition_point(first, last, [&](const auto& q) { return q[0] < end; }) - c.begin());
  }
  // Inserts n constraints at slot into every field of a store, and counts them in the ranges.
  template <class Store>
  void insertInto(Store& store, SweepRanges& r, size_t slot, size_t n) {
    Store::forEachField(
        [&](Field, auto& field) {
          if (!field.empty()) field.insert(field.begin() + slot, n, zero<typename std::decay_t<decltype(field)>::value_type>());
        },
        store);
    if (w_.needsBake & kBakeLayout) return;
    for (size_t range = r.overflowRange() + 1; range < r.start.size(); ++range) r.start[range] += uint32_t(n);
  }

  // Edge a-b becomes a-m (its slot and colour); the new edges join the overflow set.
  void updateEdges(std::vector<std::pair<uint64_t, std::array<uint32_t, 2>>>& halved,
                   const std::vector<std::array<uint32_t, 2>>& added) {
    EdgeStore& es = w_.edges;
    const ParticleStore& ps = w_.particles;
    std::sort(halved.begin(), halved.end());
    const uint32_t begin = s_.particleBegin, end = begin + s_.particleCount;
    for (size_t e = 0; e < es.size(); ++e) {
      auto& q = es.particles[e];
      if (q[0] < begin || q[0] >= end) continue;
      const uint64_t key = edgeKey(q[0], q[1]);
      const auto it = std::lower_bound(halved.begin(), halved.end(), key, [](const auto& h, uint64_t k) { return h.first < k; });
      if (it == halved.end() || it->first != key) continue;
      q = it->second;
      es.restLength[e] = (ps.rest[q[0]] - ps.rest[q[1]]).norm();
    }
    const size_t slot = overflowSlot(w_.stretchSweep, es.particles);
    insertInto(es, w_.stretchSweep, slot, added.size());
    for (size_t j = 0; j < added.size(); ++j) {
      es.particles[slot + j] = added[j];
      es.restLength[slot + j] = (ps.rest[added[j][0]] - ps.rest[added[j][1]]).norm();
      if (es.compliant()) es.compliance[slot + j] = 0.0f, es.lambda[slot + j] = 0.0f;  // refined sheets are inextensible
    }
  }

  // The stencils of the touched hinges, from the new triangles. Each keeps the fold it had:
  // its rest angle theta_p = k_p d, so the crease angle a split keeps is the one it had (d
  // changes with the triangles), and its damage; both halves of a split hinge take its own;
  // a hinge new inside an old triangle starts at rest. Existing hinges keep their slots (a
  // split hinge's first half takes its slot), new ones join the overflow set.
  void updateStencils(std::vector<Touched>& touched, uint32_t firstNew) {
    StencilStore& ss = w_.stencils;
    const uint32_t begin = s_.particleBegin, end = begin + s_.particleCount;
    std::sort(touched.begin(), touched.end());
    touched.erase(std::unique(touched.begin(), touched.end(), [](const Touched& p, const Touched& q) { return p.key == q.key; }),
                  touched.end());
    std::sort(halves_.begin(), halves_.end());
    // The store index of each hinge a write reads or keeps: the touched ones, the split ones.
    std::vector<uint64_t> wanted;
    for (const Touched& t : touched) wanted.push_back(t.key);
    for (const Half& h : halves_) wanted.push_back(h.splitKey);
    std::sort(wanted.begin(), wanted.end());
    wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
    std::vector<int64_t> slotOfWanted(wanted.size(), -1);
    for (uint32_t s = 0; s < ss.size(); ++s)
      if (const auto& q = ss.particles[s]; q[0] >= begin && q[0] < end) {
        const uint64_t key = edgeKey(q[0] - begin, q[1] - begin);
        if (const auto it = std::lower_bound(wanted.begin(), wanted.end(), key); it != wanted.end() && *it == key)
          slotOfWanted[size_t(it - wanted.begin())] = s;
      }
    const auto find = [&](uint64_t key) { return slotOfWanted[size_t(std::lower_bound(wanted.begin(), wanted.end(), key) - wanted.begin())]; };
    const auto& tris = s_.triangles;
    std::vector<StencilWrite> kept, added;
    for (const Touched& t : touched) {
      const uint32_t other = s_.neighbours[t.triangle][t.side];
      if (other == kNoTriangle) continue;  // a boundary edge: no hinge
      int64_t slot = -1, source = -1;
      if (const auto h = std::lower_bound(halves_.begin(), halves_.end(), Half{t.key, 0, false});
          h != halves_.end() && h->key == t.key) {
        source = find(h->splitKey);
        slot = h->first ? source : -1;
      } else if (uint32_t(t.key) < firstNew) {  // an old edge: its own stencil
        slot = source = find(t.key);
      }  // else new inside an old triangle: at rest
      // x0 -> x1 runs lo -> hi (in slots) along triangle 0; either way round gives the same
      // angle, (x1, x0, x3, x2) being the same hinge.
      const uint32_t so = sideOf(tris[other], tris[t.triangle][t.side], tris[t.triangle][(t.side + 1) % 3]);
      const bool forward = tris[t.triangle][t.side] < tris[t.triangle][(t.side + 1) % 3];
      const auto& t0 = forward ? tris[t.triangle] : tris[other];
      const auto& t1 = forward ? tris[other] : tris[t.triangle];
      const uint32_t k0 = forward ? t.side : so, k1 = forward ? so : t.side;
      StencilWrite write{slot, {t0[k0] + begin, t0[(k0 + 1) % 3] + begin, t0[(k0 + 2) % 3] + begin, t1[(k1 + 2) % 3] + begin},
                         0.0f, 0.0f, false};
      if (source >= 0 && ss.hasRestState()) {
        const size_t from = size_t(source);
        write.thetaP = ss.plasticCurvature[from] * ss.hingeHeight[from];
        write.damage = ss.damage[from];
        write.yielded = ss.plasticCurvature[from] != ss.restCurvature[from];
      }
      (slot >= 0 ? kept : added).push_back(write);
    }
    for (const StencilWrite& write : kept) fillStencil(size_t(write.slot), write);
    const size_t slot = overflowSlot(w_.bendSweep, ss.particles);
    insertInto(ss, w_.bendSweep, slot, added.size());
    for (size_t j = 0; j < added.size(); ++j) fillStencil(slot + j, added[j]);
  }

  // Stencil s from its particles' rest positions and the fold it carries; its compliance as
  // the bake sets it (setBendingCompliance: the same arithmetic, so a later bake keeps it).
  void fillStencil(size_t s, const StencilWrite& write) {
    StencilStore& ss = w_.stencils;
    const auto& q = write.particles;
    const auto r = [&](int j) { return w_.particles.rest[q[j]].cast<double>().eval(); };
    const BendingRest<double> rest = bendingRest<double>(r(0), r(1), r(2), r(3));
    ss.particles[s] = q;
    ss.K[s] = Vec4f(float(rest.K[0]), float(rest.K[1]), float(rest.K[2]), float(rest.K[3]));
    const auto& pinned = w_.pinned;
    float base = float(stencilAreaSum<double>(r(0), r(1), r(2), r(3)) / double(s_.material.bendingStiffness));
    if (pinned[q[0]] && pinned[q[1]] && (pinned[q[2]] || pinned[q[3]])) base *= 0.5f;
    ss.compliance[s] = base;
    ss.lambdaX[s] = ss.lambdaY[s] = ss.lambdaZ[s] = 0.0f;
    if (!ss.hasRestState()) return;
    const double d = rest.areaSum / rest.hingeLength;
    const double restCurvature = bisectorFrame<double>(r(0), r(1), r(2), r(3)).theta / d;
    const float kp = write.yielded ? float(double(write.thetaP) / d) : float(restCurvature);
    const Vec3d v = foldedRestVector<double>({rest.K[0], rest.K[1], rest.K[2], rest.K[3]}, r(0), r(1), r(2), r(3), double(kp) * d);
    ss.restVector[s] = v.cast<float>();
    ss.hingeHeight[s] = float(d);
    ss.plasticCurvature[s] = kp;
    ss.restCurvature[s] = float(restCurvature);
    ss.plasticIncrement[s] = 0.0f;
    ss.damage[s] = write.damage;
    ss.baseCompliance[s] = base;
    const PlasticMaterial& mat = w_.plasticMaterials[k_];
    ss.compliance[s] = mat.damage && write.damage > 0 ? base * (1.0f + mat.weakening * write.damage) : base;
    ss.sheet[s] = k_;
  }

  // The lumped masses from the new triangles: pins stay pinned, a driving handle keeps the
  // mass it will give back at release.
  void relumpMasses() {
    const std::vector<float> own = restInverseMasses(w_, s_);
    const uint32_t begin = s_.particleBegin;
    std::vector<uint8_t> driven(s_.particleCount, 0);
    for (HandleState& h : w_.handles)
      for (size_t j = 0; j < h.particles.size(); ++j)
        if (const uint32_t i = h.particles[j]; i >= begin && i < begin + s_.particleCount && !w_.pinned[i]) {
          h.releasedInverseMass[j] = own[i - begin];
          driven[i - begin] |= h.driving;
        }
    for (uint32_t slot = 0; slot < s_.particleCount; ++slot)
      if (!w_.pinned[begin + slot] && !driven[slot]) w_.particles.setInverseMass(begin + slot, own[slot]);
  }

  WorldState& w_;
  uint32_t k_;
  SheetRecord& s_;
  std::vector<Vec3f>& normal_;  // WorldState::refineNormals
  std::vector<float>& length_;  // WorldState::refineNormalLengths
  std::vector<uint8_t> used_;  // per triangle: in a split of this pass
  std::vector<Half> halves_;
};

}  // namespace

void splitEdges(WorldState& w, uint32_t k, std::span<const std::array<uint32_t, 2>> edges) {
  // Splits speak of the baked layout (the pins' part may wait: restore replays on a copy it
  // may put back, and that part's products it keeps).
  if (w.needsBake & kBakeLayout) bake(w);
  SheetRecord& s = w.sheets[k];
  if (s.neighbours.empty()) initRefinement(w, s);  // a sheet without refinement (tests)
  std::vector<Split> splits;
  std::vector<uint8_t> used(s.triangles.size(), 0);
  for (const auto& [a, b] : edges) {
    // The triangle that runs a -> b (as the log names it), else either.
    Split found{kNoTriangle, 0};
    for (uint32_t t = 0; t < s.triangles.size() && found.triangle == kNoTriangle; ++t)
      for (uint32_t side = 0; side < 3; ++side)
        if (s.triangles[t][side] == a && s.triangles[t][(side + 1) % 3] == b) found = {t, side};
    for (uint32_t t = 0; t < s.triangles.size() && found.triangle == kNoTriangle; ++t)
      if (const uint32_t side = sideOf(s.triangles[t], a, b); side < 3) found = {t, side};
    if (found.triangle == kNoTriangle) continue;
    const uint32_t nb = s.neighbours[found.triangle][found.side];
    if (used[found.triangle] || (nb != kNoTriangle && used[nb])) continue;  // one split a triangle, as a pass
    used[found.triangle] = 1;
    if (nb != kNoTriangle) used[nb] = 1;
    splits.push_back(found);
  }
  if (!splits.empty()) SheetRefiner(w, k).apply(splits);
}

void initRefinement(const WorldState& w, SheetRecord& s) {
  s.neighbours = triangleNeighbours(s.triangles);
  const auto rest = std::span<const Vec3f>(w.particles.rest).subspan(s.particleBegin, s.particleCount);
  s.flatCosine.resize(s.triangles.size());
  for (size_t t = 0; t < s.triangles.size(); ++t) s.flatCosine[t] = flatCosine(rest, s.triangles[t]);
}

void refineSheets(WorldState& w) {
  for (uint32_t k = 0; k < w.sheets.size(); ++k) {
    if (!w.sheets[k].refine.enabled || w.sleep[k].asleep) continue;
    SheetRefiner refiner(w, k);
    if (const std::vector<Split> splits = refiner.choose(); !splits.empty()) refiner.apply(splits);
  }
}

}  // namespace crease
