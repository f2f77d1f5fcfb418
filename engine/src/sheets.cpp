// World's sheet entities: addSheet (validation, topology, locality order, masses, rest state),
// removeSheet, pin and unpin.
#include <algorithm>
#include <numeric>

#include "engine/src/sheet_topology.hpp"
#include "engine/src/world_internal.hpp"
#include "systems/bending_kernel.hpp"

namespace crease {

namespace {

Status checkMaterial(const Material& m) {
  auto positive = [](float v) { return std::isfinite(v) && v > 0; };
  auto nonNegative = [](float v) { return std::isfinite(v) && v >= 0; };
  if (!positive(m.density)) return invalid("material density must be positive and finite (kg/m^2)");
  if (!nonNegative(m.bendingStiffness)) return invalid("material bending_stiffness must be non-negative and finite (N m)");
  if (!nonNegative(m.stretchCompliance)) return invalid("material stretch_compliance must be non-negative and finite (m/N)");
  if (!positive(m.yieldCurvature)) return invalid("material yield_curvature must be positive and finite (1/m)");
  if (!nonNegative(m.weakening)) return invalid("material weakening must be non-negative and finite");
  if (!nonNegative(m.friction)) return invalid("material friction must be non-negative and finite");
  if (!positive(m.thickness)) return invalid("material thickness must be positive and finite (m)");
  if (!nonNegative(m.collisionThickness)) return invalid("material collision_thickness must be non-negative and finite (m)");
  return Status::success();
}

}  // namespace


// Appends a sheet's constraints (local indices) to a store's index array as global indices.
// The first sheet's array is taken over rather than copied: adding a sheet holds one copy.
template <size_t N>
static void appendShifted(std::vector<std::array<uint32_t, N>>& store, std::vector<std::array<uint32_t, N>>& local,
                          uint32_t base) {
  for (auto& c : local)
    for (uint32_t& i : c) i += base;
  if (store.empty())
    store.swap(local);
  else
    store.insert(store.end(), local.begin(), local.end());
}


// Rest state of stencil s from the rest positions (DESIGN 1.4): k_p is the rest mesh's own
// curvature and r_p its bending vector in its bisector frame (both zero on a flat sheet).
// Creates the rest-state arrays on first use; sheet = -1 means the stencil's sheet is the one
// whose particles it uses.
static void addRestState(WorldState& w, size_t s, uint32_t sheet) {
  StencilStore& ss = w.stencils;
  const auto& q = ss.particles[s];
  if (sheet == uint32_t(-1)) sheet = sheetOfParticle(w, q[0]);
  const Vec3d x0 = w.particles.rest[q[0]].cast<double>(), x1 = w.particles.rest[q[1]].cast<double>();
  const Vec3d x2 = w.particles.rest[q[2]].cast<double>(), x3 = w.particles.rest[q[3]].cast<double>();
  const BendingRest<double> r = bendingRest<double>(x0, x1, x2, x3);
  const BisectorFrame<double> f = bisectorFrame<double>(x0, x1, x2, x3);
  const Vec3d v = bendingVector<double>(r.K, x0, x1, x2, x3);
  const double d = r.areaSum / r.hingeLength;
  ss.restVector.push_back(Vec3d(v.dot(f.t), v.dot(f.m), v.dot(f.b)).cast<float>());
  ss.hingeHeight.push_back(float(d));
  ss.plasticCurvature.push_back(float(f.theta / d));
  ss.plasticIncrement.push_back(0.0f);
  ss.damage.push_back(0.0f);
  ss.baseCompliance.push_back(ss.compliance[s]);
  ss.sheet.push_back(sheet);
  w.stencils.restCurvature.push_back(float(f.theta / d));
}

// 21 bits of v spread to every third bit (for 3-D Morton codes).
static uint64_t spreadBits(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// A particle order that keeps the particles of nearby constraints near in memory: the
// Z-order (Morton) curve of the rest positions. Returned only when the given order is much
// worse (mean index gap across edges more than twice the curve's): a generated grid's rows
// are already local and stay as they are. Empty = keep the given order.
static std::vector<uint32_t> localityOrder(std::span<const Vec3> x, std::span<const std::array<uint32_t, 2>> edges) {
  Vec3f lo = Vec3f::Constant(INFINITY), hi = Vec3f::Constant(-INFINITY);
  for (const Vec3& p : x) lo = lo.cwiseMin(toF(p)), hi = hi.cwiseMax(toF(p));
  // One scale for all axes: a nearly flat sheet's relief gets the few bits it deserves.
  const Vec3f scale = Vec3f::Constant(float((1 << 21) - 1) / std::max((hi - lo).maxCoeff(), 1e-12f));
  std::vector<std::pair<uint64_t, uint32_t>> keyed(x.size());
  for (uint32_t i = 0; i < x.size(); ++i) {
    const Vec3f q = (toF(x[i]) - lo).cwiseProduct(scale);
    keyed[i] = {spreadBits(uint64_t(q.x())) | spreadBits(uint64_t(q.y())) << 1 | spreadBits(uint64_t(q.z())) << 2, i};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<uint32_t> order(x.size()), slot(x.size());
  for (uint32_t k = 0; k < x.size(); ++k) order[k] = keyed[k].second, slot[keyed[k].second] = k;
  double given = 0, curve = 0;
  for (const auto& [a, b] : edges) {
    given += std::abs(double(a) - double(b));
    curve += std::abs(double(slot[a]) - double(slot[b]));
  }
  if (given <= 2.0 * curve) return {};
  return order;
}


// A particle's inverse mass from a third of its triangles' rest area (m^2), by slot.
static float inverseMassOf(const SheetRecord& s, float area, size_t slot) {
  const double scale = s.massScale.empty() ? 1.0 : double(s.massScale[slot]);
  return float(1.0 / (double(s.material.density) * area * scale));
}

Status World::addSheet(const SheetDesc& desc, SheetId* id) {
  WorldState& w = *state_;
  if (Status s = checkMaterial(desc.material); !s.ok()) return s;
  if (desc.systems & ~uint32_t(kSystemStretch | kSystemBend | kSystemBoxCollision | kSystemPlasticity | kSystemDamage |
                               kSystemSelfCollision | kSystemSelfCollisionEdges))
    return invalid("unknown system flag");
  if ((desc.systems & kSystemSelfCollisionEdges) && !(desc.systems & kSystemSelfCollision))
    return invalid("self_collision_edges needs self_collision");
  if (desc.positions.size() > w.maxParticles - std::min(w.maxParticles, w.particles.size()))
    return invalid("the sheet's " + std::to_string(desc.positions.size()) + " particles exceed the particle limit of " +
                   std::to_string(w.maxParticles));
  if (!desc.massScale.empty() && desc.massScale.size() != desc.positions.size())
    return invalid("mass scale has " + std::to_string(desc.massScale.size()) + " factors for " +
                   std::to_string(desc.positions.size()) + " particles");
  for (size_t i = 0; i < desc.massScale.size(); ++i)
    if (!std::isfinite(desc.massScale[i]) || !(desc.massScale[i] > 0))
      return invalid("mass scale of particle " + std::to_string(i) + " must be positive and finite");
  const RefineDesc& refine = desc.refine;
  if (refine.enabled) {
    if (refine.maxParticles != 0 && refine.maxParticles < desc.positions.size())
      return invalid("refine max_particles (" + std::to_string(refine.maxParticles) + ") is under the sheet's own " +
                     std::to_string(desc.positions.size()) + " particles");
    if (!std::isfinite(refine.minEdge) || refine.minEdge < 0)
      return invalid("refine min_edge must be positive and finite (m; 0 picks a quarter of the mean edge)");
    if (refine.maxSplitsPerStep == 0) return invalid("refine max_splits_per_step must be at least 1");
    if (desc.material.stretchCompliance > 0)
      return invalid("refine needs an inextensible sheet (material stretch_compliance 0)");
  }
  SheetTopology topo;
  if (Status s = buildSheetTopology(desc.positions, desc.triangles, &topo); !s.ok()) return s;
  if (refine.enabled && refine.minEdge != 0) {
    // No split may make an edge the late set would take (bake.cpp), nor a triangle near float's grain.
    double lengthSum = 0;
    for (const auto& [a, b] : topo.edges) lengthSum += (toF(desc.positions[a]) - toF(desc.positions[b])).norm();
    const double mean = lengthSum / double(topo.edges.size());
    if (refine.minEdge < WorldState::kLateEdgeFraction * mean)
      return invalid("refine min_edge (" + std::to_string(refine.minEdge) + " m) must be at least a tenth of the mean edge (" +
                     std::to_string(mean) + " m)");
  }

  SheetRecord sheet;
  sheet.particleBegin = uint32_t(w.particles.size());
  sheet.particleCount = uint32_t(desc.positions.size());
  // Renumber a badly ordered mesh for locality (validation above spoke of the caller's
  // numbering); the sheet keeps the map, and the API speaks the caller's numbering throughout.
  std::vector<Vec3> remapped;
  const std::vector<Vec3>* restPositions = &desc.positions;
  sheet.triangles = desc.triangles;
  sheet.originalOf = localityOrder(desc.positions, topo.edges);
  if (!sheet.originalOf.empty()) {
    const std::vector<uint32_t>& order = sheet.originalOf;
    sheet.slotOf.resize(order.size());
    for (uint32_t k = 0; k < order.size(); ++k) sheet.slotOf[order[k]] = k;
    const std::vector<uint32_t>& slot = sheet.slotOf;
    remapped.resize(order.size());
    std::vector<float> area(order.size());
    for (uint32_t k = 0; k < order.size(); ++k) remapped[k] = desc.positions[order[k]], area[k] = topo.vertexArea[order[k]];
    topo.vertexArea.swap(area);
    if (!desc.massScale.empty()) {
      sheet.massScale.resize(order.size());
      for (uint32_t k = 0; k < order.size(); ++k) sheet.massScale[k] = desc.massScale[order[k]];
    }
    restPositions = &remapped;
    for (auto& t : sheet.triangles)
      for (uint32_t& v : t) v = slot[v];
    // Constraints in the new order too: edges by their ends, stencils by their hinge.
    std::vector<uint32_t> byKey(topo.edges.size());
    for (auto& e : topo.edges) e = {slot[e[0]], slot[e[1]]};
    std::iota(byKey.begin(), byKey.end(), 0u);
    auto edgeKey = [](const std::array<uint32_t, 2>& e) { return std::make_pair(std::min(e[0], e[1]), std::max(e[0], e[1])); };
    std::sort(byKey.begin(), byKey.end(), [&](uint32_t a, uint32_t b) { return edgeKey(topo.edges[a]) < edgeKey(topo.edges[b]); });
    permute(byKey, topo.edges, topo.edgeArea);
    for (auto& st : topo.stencils)
      for (uint32_t& v : st) v = slot[v];
    std::sort(topo.stencils.begin(), topo.stencils.end(), [&](const auto& a, const auto& b) {
      return edgeKey({a[0], a[1]}) < edgeKey({b[0], b[1]});
    });
  }
  const std::vector<Vec3>& positions = *restPositions;
  if (sheet.originalOf.empty()) sheet.massScale = desc.massScale;
  sheet.material = desc.material;
  sheet.systems = desc.systems;
  const uint32_t base = sheet.particleBegin;

  ParticleStore& ps = w.particles;
  ps.resize(base + positions.size());
  w.pinned.resize(ps.size(), 0);
  for (size_t i = 0; i < positions.size(); ++i) {
    const Vec3f x = toF(positions[i]);
    ps.position[base + i] = ps.rest[base + i] = x;
    ps.predicted[base + i] = Vec4f(x.x(), x.y(), x.z(), inverseMassOf(sheet, topo.vertexArea[i], i));
    ps.velocity[base + i] = Vec3f::Zero();
  }

  release(topo.vertexArea);  // consumed: free each piece of the topology as soon as it is used
  double lengthSum = 0;
  for (const auto& e : topo.edges) lengthSum += (toF(positions[e[0]]) - toF(positions[e[1]])).norm();
  sheet.meanEdgeLength = float(lengthSum / double(topo.edges.size()));
  if (sheet.material.collisionThickness == 0)
    sheet.material.collisionThickness = std::max(0.25f * sheet.meanEdgeLength, sheet.material.thickness);

  if (desc.systems & kSystemStretch) {
    const bool compliant = desc.material.stretchCompliance > 0 || w.edges.compliant();
    if (compliant && !w.edges.compliant()) {  // the first compliant sheet: earlier edges are hard
      w.edges.compliance.assign(w.edges.size(), 0.0f);
      w.edges.lambda.assign(w.edges.size(), 0.0f);
    }
    w.edges.restLength.reserve(w.edges.size() + topo.edges.size());
    for (size_t e = 0; e < topo.edges.size(); ++e) {
      const auto [a, b] = topo.edges[e];
      const double length = (toF(positions[a]) - toF(positions[b])).cast<double>().norm();
      w.edges.restLength.push_back(float(length));
      // Per-unit-sheet compliance alpha_s: energy density k_s/2 eps^2 with k_s = 1/alpha_s
      // over the edge's area share A_e gives alpha_e = alpha_s L^2 / A_e (resolution independent).
      if (!compliant) continue;
      w.edges.compliance.push_back(float(double(desc.material.stretchCompliance) * length * length / double(topo.edgeArea[e])));
      w.edges.lambda.push_back(0.0f);
    }
    appendShifted(w.edges.particles, topo.edges, base);
  }
  release(topo.edges);
  release(topo.edgeArea);
  const uint32_t sheetIndex = uint32_t(w.sheets.size());
  const bool plastic = desc.systems & (kSystemPlasticity | kSystemDamage);
  if ((desc.systems & kSystemBend) && desc.material.bendingStiffness > 0) {
    const size_t count = w.stencils.size() + topo.stencils.size();
    w.stencils.K.reserve(count), w.stencils.compliance.reserve(count);
    w.stencils.lambdaX.reserve(count), w.stencils.lambdaY.reserve(count), w.stencils.lambdaZ.reserve(count);
    auto restD = [&](uint32_t i) { return toF(positions[i]).cast<double>().eval(); };
    // A rest mesh that is not flat keeps its shape: its rest angles start the rest state.
    bool curved = false;
    for (const auto& st : topo.stencils)
      curved |= std::abs(dihedralAngle<double>(restD(st[0]), restD(st[1]), restD(st[2]), restD(st[3]))) > 1e-6;
    if ((plastic || curved) && !w.stencils.hasRestState()) {
      for (size_t s = 0; s < w.stencils.size(); ++s) addRestState(w, s, uint32_t(-1));
    }
    for (const auto& st : topo.stencils) {
      const BendingRest<double> r = bendingRest<double>(restD(st[0]), restD(st[1]), restD(st[2]), restD(st[3]));
      w.stencils.K.push_back(Vec4f(float(r.K[0]), float(r.K[1]), float(r.K[2]), float(r.K[3])));
      // alpha_b = (A0 + A1) / (3 k_b) with k_b = B / 3 (DESIGN 1.3 calibration).
      w.stencils.compliance.push_back(float(r.areaSum / double(desc.material.bendingStiffness)));
      w.stencils.lambdaX.push_back(0.0f);
      w.stencils.lambdaY.push_back(0.0f);
      w.stencils.lambdaZ.push_back(0.0f);
    }
    const size_t first = w.stencils.size();
    appendShifted(w.stencils.particles, topo.stencils, base);
    if (w.stencils.hasRestState() || plastic || curved)
      for (size_t s = first; s < w.stencils.size(); ++s) addRestState(w, s, sheetIndex);
  }
  w.plasticMaterials.push_back({desc.material.yieldCurvature, desc.material.weakening,
                                bool(desc.systems & kSystemPlasticity), bool(desc.systems & kSystemDamage)});
  w.anyPlasticity |= bool(desc.systems & kSystemPlasticity);
  w.anyDamage |= bool(desc.systems & kSystemDamage);
  if (desc.systems & kSystemSelfCollision)
    sheet.selfCollision = buildSelfCollisionMesh(sheet.triangles, base, sheet.particleCount);
  sheet.sleeps = desc.sleep;
  if (refine.enabled) {
    sheet.refine = refine;
    if (sheet.refine.maxParticles == 0) sheet.refine.maxParticles = uint32_t(std::min<size_t>(4 * desc.positions.size(), UINT32_MAX));
    if (sheet.refine.minEdge == 0) sheet.refine.minEdge = 0.25f * sheet.meanEdgeLength;
    initRefinement(w, sheet);
  }
  w.sheets.push_back(std::move(sheet));
  w.sleep.emplace_back();
  w.needsBake = kBakeLayout | kBakePins;
  const uint32_t slot = w.sheetIds.add(uint32_t(w.sheets.size() - 1));
  if (id) *id = SheetId{slot, w.sheetIds.generation[slot]};
  return Status::success();
}

// Keeps the elements of every field of a store whose keep flag is set, in order.
template <class Store>
static void compact(const std::vector<uint8_t>& keep, Store& store) {
  Store::forEachField(
      [&](Field, auto& field) {
        if (field.empty()) return;  // an optional field that is not in use
        size_t out = 0;
        for (size_t k = 0; k < field.size(); ++k)
          if (keep[k]) field[out++] = field[k];
        field.resize(out);
      },
      store);
}

Status World::removeSheet(SheetId id) {
  WorldState& w = *state_;
  const uint32_t d = w.sheetIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("sheet");
  const uint32_t begin = w.sheets[d].particleBegin, count = w.sheets[d].particleCount, end = begin + count;
  const auto inSheet = [&](uint32_t i) { return i >= begin && i < end; };
  const auto shift = [&](uint32_t& i) { i -= i >= end ? count : 0; };
  // Its handles go with it (a handle holds particles of one sheet).
  for (uint32_t slot = 0; slot < w.handleIds.dense.size(); ++slot) {
    const uint32_t h = w.handleIds.dense[slot];
    if (h == IdSlots::kFree || !inSheet(w.handles[h].particles[0])) continue;
    w.handles.erase(w.handles.begin() + h);
    w.handleIds.remove(slot);
  }
  for (HandleState& h : w.handles)
    for (uint32_t& i : h.particles) shift(i);

  ParticleStore& ps = w.particles;
  auto eraseRange = [&](auto& field) { field.erase(field.begin() + begin, field.begin() + end); };
  ParticleStore::forEachField([&](Field, auto& field) { eraseRange(field); }, ps);
  eraseRange(w.pinned);

  std::vector<uint8_t> keep(w.edges.size());
  for (size_t e = 0; e < keep.size(); ++e) keep[e] = !inSheet(w.edges.particles[e][0]);
  compact(keep, w.edges);
  for (auto& e : w.edges.particles)
    for (uint32_t& i : e) shift(i);

  StencilStore& ss = w.stencils;
  keep.assign(ss.size(), 0);
  for (size_t s = 0; s < keep.size(); ++s) keep[s] = !inSheet(ss.particles[s][0]);
  compact(keep, ss);
  for (auto& st : ss.particles)
    for (uint32_t& i : st) shift(i);
  for (uint32_t& s : ss.sheet) s -= s > d ? 1 : 0;

  w.sheets.erase(w.sheets.begin() + d);
  w.sleep.erase(w.sleep.begin() + d);
  w.plasticMaterials.erase(w.plasticMaterials.begin() + d);
  w.sheetIds.remove(id.index);
  w.anyPlasticity = w.anyDamage = false;
  for (size_t k = 0; k < w.sheets.size(); ++k) {
    SheetRecord& s = w.sheets[k];
    if (k >= d) {
      s.particleBegin -= count;
      if (s.systems & kSystemSelfCollision)
        s.selfCollision = buildSelfCollisionMesh(s.triangles, s.particleBegin, s.particleCount);
    }
    w.anyPlasticity |= w.plasticMaterials[k].plasticity;
    w.anyDamage |= w.plasticMaterials[k].damage;
  }
  w.contacts.clear();
  w.selfContacts.clear();
  w.needsBake = kBakeLayout | kBakePins;
  return Status::success();
}


// The particles' own inverse masses, as addSheet gave them: density times a third of the
// area of each particle's triangles on the rest sheet (summed in the same order: same bits).
std::vector<float> restInverseMasses(const WorldState& w, const SheetRecord& s) {
  std::vector<float> vertexArea(s.particleCount, 0.0f);
  for (const auto& t : s.triangles) {
    const Vec3d a = w.particles.rest[s.particleBegin + t[0]].cast<double>();
    const Vec3d b = w.particles.rest[s.particleBegin + t[1]].cast<double>();
    const Vec3d c = w.particles.rest[s.particleBegin + t[2]].cast<double>();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    for (uint32_t v : t) vertexArea[v] += float(area / 3.0);
  }
  for (uint32_t k = 0; k < s.particleCount; ++k) vertexArea[k] = inverseMassOf(s, vertexArea[k], k);
  return vertexArea;
}

Status World::pin(SheetId id, std::span<const uint32_t> particles) {
  WorldState& w = *state_;
  const SheetRecord* sheet = findSheet(w, id);
  if (!sheet) return Status::error(StatusCode::kStaleId, "no such sheet");
  for (uint32_t i : particles)
    if (i >= sheet->particleCount)
      return invalid("pin particle " + std::to_string(i) + " is out of range (the sheet has " +
                     std::to_string(sheet->particleCount) + ")");
  for (uint32_t local : particles) {
    const uint32_t i = sheet->particleBegin + sheet->slot(local);
    w.particles.setInverseMass(i, 0.0f);
    w.particles.velocity[i] = Vec3f::Zero();
    w.pinned[i] = 1;
    for (HandleState& h : w.handles)
      for (size_t k = 0; k < h.particles.size(); ++k)
        if (h.particles[k] == i) h.releasedInverseMass[k] = 0.0f;
  }
  w.needsBake |= kBakePins;
  wakeSheet(w, w.sheetIds.find(id.index, id.generation));
  return Status::success();
}

Status World::unpin(SheetId id, std::span<const uint32_t> particles) {
  WorldState& w = *state_;
  const SheetRecord* sheet = findSheet(w, id);
  if (!sheet) return staleId("sheet");
  for (uint32_t i : particles)
    if (i >= sheet->particleCount)
      return invalid("unpin particle " + std::to_string(i) + " is out of range (the sheet has " +
                     std::to_string(sheet->particleCount) + ")");
  const std::vector<float> own = restInverseMasses(w, *sheet);
  for (uint32_t local : particles) {
    const uint32_t slot = sheet->slot(local), i = sheet->particleBegin + slot;
    if (!w.pinned[i]) continue;
    const float inverseMass = own[slot];
    w.pinned[i] = 0;
    bool driven = false;  // a driving handle keeps it kinematic and gives the mass back at release
    for (HandleState& h : w.handles)
      for (size_t k = 0; k < h.particles.size(); ++k)
        if (h.particles[k] == i) {
          h.releasedInverseMass[k] = inverseMass;
          driven |= h.driving;
        }
    if (!driven) w.particles.setInverseMass(i, inverseMass);
  }
  w.needsBake |= kBakePins;
  wakeSheet(w, w.sheetIds.find(id.index, id.generation));
  return Status::success();
}

}  // namespace crease
