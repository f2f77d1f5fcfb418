#include "crease/world.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <Eigen/LU>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>
#include <numeric>
#include <string>
#include <chrono>
#include <thread>
#include <tuple>
#include <type_traits>

#include "crease/tbb_arena.hpp"
#include "engine/src/sheet_topology.hpp"
#include "engine/src/world_state.hpp"
#include "systems/bending_kernel.hpp"
#include "systems/bending_system.hpp"
#include "systems/box_collision_system.hpp"
#include "engine/src/diagnostics.hpp"
#include "systems/intersection_check.hpp"
#include "systems/kinematics_system.hpp"
#include "systems/predict_system.hpp"
#include "systems/simd.hpp"
#include "systems/jacobi_system.hpp"
#include "systems/stretch_system.hpp"
#include "systems/tether_system.hpp"
#include "systems/update_system.hpp"

namespace crease {
namespace {

Status invalid(std::string m) { return Status::error(StatusCode::kInvalidArgument, std::move(m)); }
bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
Vec3f toF(Vec3 v) { return {v.x, v.y, v.z}; }
Vec3 toV(const Vec3f& v) { return {v.x(), v.y(), v.z()}; }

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

Status checkKeys(const std::vector<Keyframe>& keys, const char* what) {
  for (size_t k = 0; k < keys.size(); ++k) {
    if (!std::isfinite(keys[k].time) || keys[k].time < 0 || !finite(keys[k].offset))
      return invalid(std::string(what) + " key " + std::to_string(k) + " must have a finite time >= 0 and a finite offset");
    if (k > 0 && keys[k].time < keys[k - 1].time)
      return invalid(std::string(what) + " key " + std::to_string(k) + " comes before the key preceding it");
  }
  return Status::success();
}

std::vector<KeyframeF> toKeys(const std::vector<Keyframe>& keys) {
  std::vector<KeyframeF> out;
  for (const Keyframe& k : keys) out.push_back({k.time, toF(k.offset)});
  return out;
}

// Reorders every field of a store the same way, in place: field[k] = old field[order[k]].
// Follows each cycle of the permutation once (a bit per element), so the bake's peak memory
// is the stores plus the colouring, never a second copy of a field.
template <class... Fields>
void permute(const std::vector<uint32_t>& order, Fields&... fields) {
  std::vector<bool> done(order.size(), false);
  for (size_t start = 0; start < order.size(); ++start) {
    if (done[start]) continue;
    auto saved = std::make_tuple(fields[start]...);
    size_t k = start;
    for (;;) {
      done[k] = true;
      const size_t next = order[k];
      if (next == start) break;
      ((fields[k] = fields[next]), ...);
      k = next;
    }
    std::apply([&](const auto&... value) { ((fields[k] = value), ...); }, saved);
  }
}

// Frees a vector's memory (`v = {}` would assign an empty initializer list and keep it).
template <class T>
void release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

SweepRanges serialRanges(size_t n) { return {{0, uint32_t(n)}, 0, true}; }

// The banded layout of a colouring (SweepRanges) and the store order that realises it, or
// false when some constraint reaches past the next band (the caller then uses one band).
// The colouring covers the constraints not marked `late`; those go to the late set, last.
template <size_t N>
bool bandedLayout(const Colouring& c, std::span<const std::array<uint32_t, N>> constraints,
                  std::span<const uint8_t> late, uint32_t bandSize, int bands, SweepRanges* ranges,
                  std::vector<uint32_t>* order) {
  const int evenBands = (bands + 1) / 2;
  const auto slotOf = [&](uint32_t band) { return band % 2 == 0 ? band / 2 : uint32_t(evenBands) + band / 2; };
  const uint32_t colours = uint32_t(c.colours), overflowKey = uint32_t(bands) * colours;
  const bool hasLate = c.order.size() < constraints.size();
  const uint32_t lateKey = overflowKey + (c.hasOverflow ? 1 : 0);
  std::vector<uint32_t> key(constraints.size());
  for (size_t i = 0; i < late.size(); ++i)
    if (late[i]) key[i] = lateKey;
  for (size_t r = 0; r + 1 < c.colourStart.size(); ++r)
    for (uint32_t k = c.colourStart[r]; k < c.colourStart[r + 1]; ++k) {
      const uint32_t i = c.order[k];
      if (int(r) >= c.colours) {
        key[i] = overflowKey;
        continue;
      }
      const auto [lo, hi] = std::minmax_element(constraints[i].begin(), constraints[i].end());
      const uint32_t band = *lo / bandSize;
      if (*hi / bandSize > band + 1) return false;
      key[i] = slotOf(band) * colours + uint32_t(r);
    }
  // Counting sort by key, stable: within a range the constraints keep their order.
  ranges->start.assign(lateKey + (hasLate ? 2 : 1), 0);
  for (uint32_t k : key) ++ranges->start[k + 1];
  for (size_t r = 1; r < ranges->start.size(); ++r) ranges->start[r] += ranges->start[r - 1];
  std::vector<uint32_t> cursor(ranges->start.begin(), ranges->start.end() - 1);
  order->resize(constraints.size());
  for (uint32_t i = 0; i < key.size(); ++i) (*order)[cursor[key[i]]++] = i;
  ranges->colours = c.colours;
  ranges->hasOverflow = c.hasOverflow;
  ranges->hasLate = hasLate;
  ranges->lowerBound = c.lowerBound;
  ranges->bands = bands;
  ranges->evenBands = evenBands;
  return true;
}

// The topology's own constraint order: by edge, or by a stencil's hinge edge, (min, max).
// Empty when the store is in it already (a first bake); a rebake restores it before
// colouring, so the same world always gets the same layout.
template <size_t N>
std::vector<uint32_t> canonicalOrder(const std::vector<std::array<uint32_t, N>>& c) {
  const auto key = [&](uint32_t i) { return std::pair(std::min(c[i][0], c[i][1]), std::max(c[i][0], c[i][1])); };
  std::vector<uint32_t> order(c.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto less = [&](uint32_t a, uint32_t b) { return key(a) < key(b); };
  if (std::is_sorted(order.begin(), order.end(), less)) return {};
  std::stable_sort(order.begin(), order.end(), less);
  return order;
}

// Colours a store's constraints but the late ones and lays them out in bands (falling back
// to one band).
template <size_t N>
SweepRanges layOut(std::span<const std::array<uint32_t, N>> constraints, std::span<const uint8_t> written,
                   std::span<const uint8_t> late, uint32_t bandSize, int bands, std::vector<uint32_t>* order) {
  Colouring c;
  if (std::find(late.begin(), late.end(), uint8_t(1)) == late.end()) {
    c = colourConstraints(constraints, written);
  } else {
    std::vector<std::array<uint32_t, N>> coloured;  // the others, and where each came from
    std::vector<uint32_t> index;
    for (uint32_t i = 0; i < constraints.size(); ++i)
      if (!late[i]) coloured.push_back(constraints[i]), index.push_back(i);
    c = colourConstraints(std::span<const std::array<uint32_t, N>>(coloured), written);
    for (uint32_t& i : c.order) i = index[i];
  }
  SweepRanges ranges;
  if (!bandedLayout<N>(c, constraints, late, bandSize, bands, &ranges, order))
    bandedLayout<N>(c, constraints, late, UINT32_MAX, 1, &ranges, order);
  return ranges;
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

// The index of the sheet that owns particle i.
static uint32_t sheetOfParticle(const WorldState& w, uint32_t i) {
  for (uint32_t k = 0; k < w.sheets.size(); ++k)
    if (i >= w.sheets[k].particleBegin && i < w.sheets[k].particleBegin + w.sheets[k].particleCount) return k;
  return uint32_t(-1);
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

World::World() : state_(std::make_unique<WorldState>()) {}
World::~World() = default;

Status World::create(const WorldDesc& desc, std::unique_ptr<World>* out) {
  auto world = std::make_unique<World>();
  for (const Status& s : {world->setGravity(desc.gravity), world->setSolver(desc.solver),
                          world->setThreads(desc.threads), world->setMaxParticles(desc.maxParticles)})
    if (!s.ok()) return s;
  *out = std::move(world);
  return Status::success();
}

Status World::setGravity(Vec3 g) {
  if (!finite(g)) return invalid("gravity must be finite (m/s^2)");
  state_->gravity = toF(g);
  return Status::success();
}

Status World::setSolver(const SolverSettings& s) {
  if (s.substeps < 1) return invalid("solver substeps must be at least 1");
  if (s.iterations < 1) return invalid("solver iterations must be at least 1");
  if (!std::isfinite(s.damping) || s.damping < 0) return invalid("solver damping must be non-negative and finite (1/s)");
  if (s.method != SolverMethod::kColoredGaussSeidel && s.method != SolverMethod::kSerialGaussSeidel &&
      s.method != SolverMethod::kJacobi && s.method != SolverMethod::kPbd)
    return invalid("unknown solver method");
  if (!(s.relaxation > 0 && s.relaxation < 2)) return invalid("solver relaxation must be in (0, 2)");
  if (s.maxSubstepFactor < 1 || s.maxSubstepFactor > 1024)
    return invalid("solver max_substep_factor must be in [1, 1024]");
  if (!(std::isfinite(s.strainLimit) && s.strainLimit > 0)) return invalid("solver strain_limit must be positive and finite");
  if (!(s.strainCap >= 0 && s.strainCap < 1)) return invalid("solver strain_cap must be in [0, 1)");
  if (!(s.chebyshevRho >= 0 && s.chebyshevRho < 1)) return invalid("solver chebyshev_rho must be in [0, 1)");
  if (s.global != GlobalSolve::kOff && s.global != GlobalSolve::kDirect) return invalid("unknown solver global");
  if (s.global != GlobalSolve::kOff && s.method == SolverMethod::kPbd)
    return invalid("solver global must be off with method pbd (plain PBD has no compliance for it to honour)");
  if (!(std::isfinite(s.globalStiffness) && s.globalStiffness > 0))
    return invalid("solver global_stiffness must be positive and finite");
  if (s.method != state_->solver.method || s.vectorize != state_->solver.vectorize || s.global != state_->solver.global ||
      s.globalStiffness != state_->solver.globalStiffness)
    state_->needsBake = true;
  if (s.chebyshevRho == 0) {  // its history is scratch: let it go
    state_->chebyshevPositions = {};
    state_->chebyshevLambda = {};
  }
  state_->solver = s;
  state_->substepsHeld = 0;  // new settings may help where the old ones did not
  return Status::success();
}

Status World::setThreads(int threads) {
  if (threads < 0) return invalid("threads must be at least 1 (or 0 for every hardware thread)");
  const int n = threads == 0 ? int(std::max(1u, std::thread::hardware_concurrency())) : threads;
  WorldState& w = *state_;
  w.threads = n;
  w.ownArena = nullptr;
  w.ownPool = nullptr;
  w.hostFor = {};
#ifdef CREASE_STD_THREADS
  w.ownPool = n > 1 ? std::make_unique<ThreadPool>(n) : nullptr;
  if (w.ownPool) w.hostFor = w.ownPool->parallelFor();
#else
  w.ownArena = n > 1 ? std::make_unique<tbb::task_arena>(n) : nullptr;
#endif
  w.arena = w.ownArena.get();
  return Status::success();
}

Status World::setParallelFor(const ParallelFor& parallelFor, int workers) {
  if (!parallelFor.run) return invalid("the parallel-for needs a run function");
  if (workers < 1) return invalid("the parallel-for's workers must be at least 1");
  state_->threads = workers;
  state_->ownArena = nullptr;
  state_->ownPool = nullptr;
  state_->arena = nullptr;
  state_->hostFor = parallelFor;
  return Status::success();
}

Status setTaskArena(World& world, tbb::task_arena& arena) {
  WorldState& w = world.state();
  w.threads = std::max(1, arena.max_concurrency());
  w.ownArena = nullptr;
  w.ownPool = nullptr;
  w.arena = &arena;
  w.hostFor = {};
  return Status::success();
}

Status World::setMaxParticles(size_t limit) {
  if (limit == 0) return invalid("the particle limit must be at least 1");
  state_->maxParticles = limit;
  return Status::success();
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
  SheetTopology topo;
  if (Status s = buildSheetTopology(desc.positions, desc.triangles, &topo); !s.ok()) return s;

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
  w.sheets.push_back(std::move(sheet));
  w.needsBake = true;
  const uint32_t slot = w.sheetIds.add(uint32_t(w.sheets.size() - 1));
  if (id) *id = SheetId{slot, w.sheetIds.generation[slot]};
  return Status::success();
}

static Status staleId(const char* what) { return Status::error(StatusCode::kStaleId, std::string("no such ") + what); }

// Keeps the elements of every field whose keep flag is set, in order.
template <class... Fields>
static void compact(const std::vector<uint8_t>& keep, Fields&... fields) {
  auto one = [&](auto& field) {
    if (field.empty()) return;  // an optional field that is not in use
    size_t out = 0;
    for (size_t k = 0; k < field.size(); ++k)
      if (keep[k]) field[out++] = field[k];
    field.resize(out);
  };
  (one(fields), ...);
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
  eraseRange(ps.predicted), eraseRange(ps.position), eraseRange(ps.velocity), eraseRange(ps.rest), eraseRange(w.pinned);

  std::vector<uint8_t> keep(w.edges.size());
  for (size_t e = 0; e < keep.size(); ++e) keep[e] = !inSheet(w.edges.particles[e][0]);
  compact(keep, w.edges.particles, w.edges.restLength, w.edges.compliance, w.edges.lambda);
  for (auto& e : w.edges.particles)
    for (uint32_t& i : e) shift(i);

  StencilStore& ss = w.stencils;
  keep.assign(ss.size(), 0);
  for (size_t s = 0; s < keep.size(); ++s) keep[s] = !inSheet(ss.particles[s][0]);
  compact(keep, ss.particles, ss.K, ss.compliance, ss.lambdaX, ss.lambdaY, ss.lambdaZ, ss.restVector, ss.hingeHeight,
          ss.plasticCurvature, ss.restCurvature, ss.plasticIncrement, ss.damage, ss.baseCompliance, ss.sheet);
  for (auto& st : ss.particles)
    for (uint32_t& i : st) shift(i);
  for (uint32_t& s : ss.sheet) s -= s > d ? 1 : 0;

  w.sheets.erase(w.sheets.begin() + d);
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
  w.needsBake = true;
  return Status::success();
}

// The particles' own inverse masses, as addSheet gave them: density times a third of the
// area of each particle's triangles on the rest sheet (summed in the same order: same bits).
static std::vector<float> restInverseMasses(const WorldState& w, const SheetRecord& s) {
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
  w.needsBake = true;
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
  w.needsBake = true;
  return Status::success();
}

Status World::addBox(const BoxDesc& desc, BoxId* id) {
  WorldState& w = *state_;
  if (!finite(desc.min) || !finite(desc.max)) return invalid("box min and max must be finite (m)");
  if (desc.min.x > desc.max.x || desc.min.y > desc.max.y || desc.min.z > desc.max.z)
    return invalid("box min exceeds its max");
  if (!std::isfinite(desc.friction) || desc.friction < 0) return invalid("box friction must be non-negative and finite");
  if (Status s = checkKeys(desc.keys, "box"); !s.ok()) return s;
  BoxRecord rec{toF(desc.min), toF(desc.max), toKeys(desc.keys)};
  const Vec3f offset = evaluateKeys(rec.keys, w.time);
  w.boxes.push_back({rec.restMin + offset, rec.restMax + offset, Vec3f::Zero(), desc.friction});
  w.boxRecords.push_back(std::move(rec));
  const uint32_t slot = w.boxIds.add(uint32_t(w.boxes.size() - 1));
  if (id) *id = BoxId{slot, w.boxIds.generation[slot]};
  return Status::success();
}

Status World::removeBox(BoxId id) {
  WorldState& w = *state_;
  const uint32_t d = w.boxIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("box");
  w.boxes.erase(w.boxes.begin() + d);
  w.boxRecords.erase(w.boxRecords.begin() + d);
  w.boxIds.remove(id.index);
  w.contacts.clear();
  return Status::success();
}

// Two keys, from now (what `current` is) to `seconds` later: a motion the host steers.
static std::vector<KeyframeF> keysTo(double now, const Vec3f& current, const Vec3f& target, float seconds) {
  return {{float(now), current}, {float(now + seconds), target}};
}

Status World::setBoxTarget(BoxId id, Vec3 min, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.boxIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("box");
  if (!finite(min)) return invalid("box target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("box target seconds must be >= 0 and finite");
  BoxRecord& r = w.boxRecords[d];
  r.keys = keysTo(w.time, w.boxes[d].min - r.restMin, toF(min) - r.restMin, seconds);
  return Status::success();
}

Status World::addHandle(const HandleDesc& desc, HandleId* id) {
  WorldState& w = *state_;
  const SheetRecord* sheet = findSheet(w, desc.sheet);
  if (!sheet) return Status::error(StatusCode::kStaleId, "no such sheet");
  if (desc.particles.empty()) return invalid("a handle needs at least one particle");
  if (std::isnan(desc.release) || desc.release < 0) return invalid("handle release must be a time >= 0 (s)");
  if (Status s = checkKeys(desc.keys, "handle"); !s.ok()) return s;
  HandleState h;
  for (uint32_t local : desc.particles) {
    if (local >= sheet->particleCount)
      return invalid("handle particle " + std::to_string(local) + " is out of range (the sheet has " +
                     std::to_string(sheet->particleCount) + ")");
    const uint32_t i = sheet->particleBegin + sheet->slot(local);
    for (const HandleState& other : w.handles)
      if (other.driving && std::find(other.particles.begin(), other.particles.end(), i) != other.particles.end())
        return invalid("handle particle " + std::to_string(local) + " is already driven by another handle");
    if (std::find(h.particles.begin(), h.particles.end(), i) != h.particles.end())
      return invalid("handle particle " + std::to_string(local) + " is listed twice");
    h.particles.push_back(i);
  }
  h.keys = toKeys(desc.keys);
  h.release = desc.release;
  for (uint32_t i : h.particles) {
    h.releasedInverseMass.push_back(w.particles.inverseMass(i));
    w.particles.setInverseMass(i, 0.0f);  // kinematic while driven
  }
  w.handles.push_back(std::move(h));
  w.needsBake = true;  // its particles leave the tethers
  const uint32_t slot = w.handleIds.add(uint32_t(w.handles.size() - 1));
  if (id) *id = HandleId{slot, w.handleIds.generation[slot]};
  return Status::success();
}

Status World::removeHandle(HandleId id) {
  WorldState& w = *state_;
  const uint32_t d = w.handleIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("handle");
  const HandleState& h = w.handles[d];
  if (h.driving)
    for (size_t k = 0; k < h.particles.size(); ++k) w.particles.setInverseMass(h.particles[k], h.releasedInverseMass[k]);
  w.handles.erase(w.handles.begin() + d);
  w.handleIds.remove(id.index);
  w.needsBake = true;  // its particles may anchor tethers again
  return Status::success();
}

Status World::setHandleTarget(HandleId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.handleIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("handle");
  if (!finite(offset)) return invalid("handle target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("handle target seconds must be >= 0 and finite");
  HandleState& h = w.handles[d];
  if (!h.driving) return invalid("the handle has been released");
  h.keys = keysTo(w.time, evaluateKeys(h.keys, w.time), toF(offset), seconds);
  return Status::success();
}

// Bending compliance from the pins (DESIGN 1.3 with one addition). A stencil's compliance
// alpha_b = (A0 + A1) / B spreads its hinge's angle over both triangles. When one of them is
// pinned whole (a clamp), only the free one can curve: it holds the same angle over half the
// width, at twice the energy, so alpha_b halves. Without this a clamped cantilever behaves as
// if it were longer by half a row: 17% too much tip drop at 12 rows, an error of first order
// in the row spacing; with it, second order (0.7% at 12 rows for a chain of hinges).
static void setBendingCompliance(WorldState& w) {
  StencilStore& ss = w.stencils;
  const auto& pinned = w.pinned;
  release(ss.alongNormal);
  for (size_t s = 0; s < ss.size(); ++s) {
    const auto& q = ss.particles[s];
    const SheetRecord& sheet = w.sheets[ss.hasRestState() ? ss.sheet[s] : sheetOfParticle(w, q[0])];
    if (sheet.bendsAlongNormal(w.solver.method)) {
      ss.alongNormal.resize(ss.size());
      ss.alongNormal[s] = 1;
    }
    const auto rest = [&](uint32_t i) { return w.particles.rest[i].cast<double>().eval(); };
    const double areaSum = stencilAreaSum<double>(rest(q[0]), rest(q[1]), rest(q[2]), rest(q[3]));
    float base = float(areaSum / double(sheet.material.bendingStiffness));
    if (pinned[q[0]] && pinned[q[1]] && (pinned[q[2]] || pinned[q[3]])) base *= 0.5f;
    if (!ss.hasRestState()) {
      ss.compliance[s] = base;
      continue;
    }
    ss.baseCompliance[s] = base;
    const PlasticMaterial& mat = w.plasticMaterials[ss.sheet[s]];
    ss.compliance[s] = mat.damage && ss.damage[s] > 0 ? base * (1.0f + mat.weakening * ss.damage[s]) : base;
  }
}

// The sheets the global step covers (GlobalSolve), and per stencil whether it is one of theirs.
static std::vector<GlobalSheet> globalSheets(const WorldState& w, std::vector<uint8_t>* coveredStencil) {
  std::vector<GlobalSheet> sheets;
  coveredStencil->clear();
  if (w.solver.global == GlobalSolve::kOff) return sheets;
  std::vector<uint8_t> coveredParticle(w.particles.size(), 0);
  for (const SheetRecord& s : w.sheets) {
    if (!s.stretchRigid(w.solver.method)) continue;
    double mass = 0;  // the particles' own masses: the stiffness does not depend on pins or handles
    for (const float inverse : restInverseMasses(w, s)) mass += 1.0 / double(inverse);
    sheets.push_back({s.particleBegin, s.particleBegin + s.particleCount,
                      double(w.solver.globalStiffness) * mass / double(s.particleCount)});
    std::fill_n(coveredParticle.begin() + s.particleBegin, s.particleCount, uint8_t(1));
  }
  if (sheets.empty()) return sheets;
  coveredStencil->resize(w.stencils.size());
  for (size_t k = 0; k < w.stencils.size(); ++k) (*coveredStencil)[k] = coveredParticle[w.stencils.particles[k][0]];
  return sheets;
}

// Colours the constraint graph and permutes the stores so every colour is one range. The
// stencils the global step solves leave the bending sweep: they are its late range, last.
void bake(WorldState& w) {
  StencilStore& ss = w.stencils;
  const auto permuteStencils = [&](const std::vector<uint32_t>& order) {
    permute(order, ss.particles, ss.K, ss.compliance, ss.lambdaX, ss.lambdaY, ss.lambdaZ);
    if (!ss.alongNormal.empty()) permute(order, ss.alongNormal);
    if (ss.hasRestState())
      permute(order, ss.restVector, ss.hingeHeight, ss.plasticCurvature, ss.plasticIncrement, ss.damage,
              ss.baseCompliance, ss.sheet, ss.restCurvature);
  };
  setBendingCompliance(w);
  if (const std::vector<uint32_t> order = canonicalOrder(w.edges.particles); !order.empty()) {
    permute(order, w.edges.particles, w.edges.restLength);
    if (w.edges.compliant()) permute(order, w.edges.compliance, w.edges.lambda);
  }
  if (const std::vector<uint32_t> order = canonicalOrder(ss.particles); !order.empty()) permuteStencils(order);
  std::vector<uint8_t> global;
  const std::vector<GlobalSheet> globalCovered = globalSheets(w, &global);
  std::vector<uint8_t> written(w.particles.size());
  for (size_t i = 0; i < written.size(); ++i) written[i] = !w.pinned[i];
  if (w.solver.method == SolverMethod::kColoredGaussSeidel || w.solver.method == SolverMethod::kPbd) {
    // Bands of about kBandParticles particles when there are enough of them to share out.
    const size_t n = w.particles.size();
    const int bands = w.banding ? int(std::min<size_t>(n / WorldState::kBandParticles, 1u << 16)) : 0;
    const uint32_t bandSize = bands >= WorldState::kMinBands ? uint32_t((n + bands - 1) / bands) : UINT32_MAX;
    const int bandCount = bands >= WorldState::kMinBands ? bands : 1;
    // Gauss-Seidel leaves each constraint the error of the projections after it, about the same
    // distance for every edge; on a 0.1 mm edge beside 2 cm ones (slivers) that read as 47%
    // strain, most of it from the bending sweep. Edges under kLateEdgeFraction of their sheet's
    // mean length are solved in order after the bending sweep instead (the late set), last to
    // move. Edges come in canonical order (by lower particle), so sheets come one after another.
    // (Empty when there are none: most sheets, whose bake then allocates nothing for it.)
    std::vector<uint8_t> late;
    for (size_t e = 0, k = 0; e < w.edges.size(); ++e) {
      const uint32_t a = std::min(w.edges.particles[e][0], w.edges.particles[e][1]);
      while (a >= w.sheets[k].particleBegin + w.sheets[k].particleCount) ++k;
      if (!(w.edges.restLength[e] < WorldState::kLateEdgeFraction * w.sheets[k].meanEdgeLength)) continue;
      late.resize(w.edges.size());
      late[e] = 1;
    }
    std::vector<uint32_t> order;
    w.stretchSweep = layOut(std::span<const std::array<uint32_t, 2>>(w.edges.particles), written,
                            std::span<const uint8_t>(late), bandSize, bandCount, &order);
    permute(order, w.edges.particles, w.edges.restLength);
    if (w.edges.compliant()) permute(order, w.edges.compliance, w.edges.lambda);
    w.bendSweep = layOut(std::span<const std::array<uint32_t, 4>>(ss.particles), written,
                         std::span<const uint8_t>(global), bandSize, bandCount, &order);
    permuteStencils(order);
  } else {
    w.stretchSweep = serialRanges(w.edges.size());
    w.bendSweep = serialRanges(w.stencils.size());
    if (!global.empty()) {  // the swept stencils first, in order, then the global step's
      std::vector<uint32_t> order(ss.size());
      std::iota(order.begin(), order.end(), 0u);
      std::stable_partition(order.begin(), order.end(), [&](uint32_t k) { return !global[k]; });
      permuteStencils(order);
      const auto swept = uint32_t(std::count(global.begin(), global.end(), uint8_t(0)));
      w.bendSweep.start = {0, swept, uint32_t(ss.size())};
      w.bendSweep.hasLate = true;
    }
  }
  const uint32_t swept = sweptEnd(w.bendSweep);
  buildGlobalStep(w.globalStep, globalCovered, w.particles.size(), w.edges, swept, uint32_t(ss.size()));
  if (w.solver.method == SolverMethod::kJacobi) {
    const size_t n = w.particles.size();
    w.stretchAdjacency = buildJacobiAdjacency<2>(std::span<const std::array<uint32_t, 2>>(w.edges.particles), n, written);
    w.bendAdjacency =
        buildJacobiAdjacency<4>(std::span<const std::array<uint32_t, 4>>(w.stencils.particles).first(swept), n, written);
    w.jacobiDelta.assign(std::max(2 * w.edges.size(), 4 * w.stencils.size()), Vec3f::Zero());
  } else {
    w.stretchAdjacency = {};
    w.bendAdjacency = {};
    release(w.jacobiDelta);
  }
  // Tethers for sheets whose stretch the solve holds rigid; only permanent pins anchor them.
  std::vector<TetherSheet> tethered;
  for (const SheetRecord& s : w.sheets)
    if (s.stretchRigid(w.solver.method))
      tethered.push_back({s.particleBegin, s.particleBegin + s.particleCount, s.triangles});
  buildTethers(w.particles, w.pinned, tethered, w.tethers);
  w.useAvx2 = w.solver.vectorize && cpuHasAvx2();
  w.strainCap = {};  // its adjacency names the old edge order
  w.needsBake = false;
}

// Runs solve(begin, end, independent) over every range of a sweep in order. A colour's
// constraints share no written particle (independent = true: they may be solved in any
// order, eight at a time, or across the arena's threads when the colour is large enough);
// the overflow set is solved in order on the calling thread. Colours are split statically,
// so a thread meets the same region of the sheet in every colour and keeps it in its cache.
// Runs body(b, e) over blocks of [begin, end) on the world's threads: the host's job system
// when it gave one, else oneTBB with a static partition in the current arena. Inline when
// one thread or a small range (small sheets pay no threading).
template <class F>
static void parallelBlocks(const WorldState& w, size_t begin, size_t end, size_t grain, F&& body) {
  if (w.threads == 1 || end - begin <= grain) return body(begin, end);
  if (w.hostFor.run) {
    using Body = std::remove_reference_t<F>;
    struct Context {
      Body* body;
      size_t begin;
    } context{&body, begin};
    const ParallelFor::Body run = [](void* c, size_t b, size_t e) {
      const Context& x = *static_cast<Context*>(c);
      (*x.body)(x.begin + b, x.begin + e);
    };
    w.hostFor.run(w.hostFor.host, end - begin, grain, run, &context);
    return;
  }
  tbb::parallel_for(
      tbb::blocked_range<size_t>(begin, end, grain),
      [&](const tbb::blocked_range<size_t>& b) { body(b.begin(), b.end()); }, tbb::static_partitioner());
}

// Independent work over [0, n), in parallel blocks when large enough.
template <class F>
static void forRange(const WorldState& w, size_t n, F&& body) {
  if (n < WorldState::kParallelThreshold) return body(size_t(0), n);
  parallelBlocks(w, 0, n, WorldState::kBlockSize, body);
}

template <class F>
static void sweep(const WorldState& w, const SweepRanges& r, F&& solve) {
  if (r.bands == 1) {
    for (int k = 0; k < r.colours; ++k)
      forRange(w, r.start[k + 1] - r.start[k], [&, k](size_t b, size_t e) { solve(r.start[k] + b, r.start[k] + e, true); });
  } else {
    // Even bands in parallel, then odd bands; each band runs through its colours in turn.
    const auto bandsOf = [&](size_t first, size_t last) {
      for (size_t slot = first; slot < last; ++slot)
        for (int k = 0; k < r.colours; ++k) {
          const size_t range = r.range(int(slot), k);
          solve(r.start[range], r.start[range + 1], true);
        }
    };
    parallelBlocks(w, 0, size_t(r.evenBands), 1, bandsOf);
    parallelBlocks(w, size_t(r.evenBands), size_t(r.bands), 1, bandsOf);
  }
  if (r.hasOverflow) solve(r.start[r.overflowRange()], r.start[r.overflowRange() + 1], false);
}

// Ties to pins (one per particle), then ties to corners level by level, a level's corners in
// parallel (they share no particle) and each corner's ties in turn.
static void solveAllTethers(WorldState& w) {
  const TetherStore& ts = w.tethers;
  ParticleStore& ps = w.particles;
  forRange(w, ts.pinTies, [&](size_t b, size_t e) { solveTethers(ts, ps, b, e); });
  const auto groups = [&](size_t first, size_t last) {
    for (size_t g = first; g < last; ++g) solveCornerTies(ts, ps, ts.groupStart[g], ts.groupStart[g + 1]);
  };
  for (size_t k = 0; k + 1 < ts.levelStart.size(); ++k) {
    const size_t first = ts.levelStart[k], last = ts.levelStart[k + 1];
    if (ts.groupStart[last] - ts.groupStart[first] < WorldState::kParallelThreshold)
      groups(first, last);
    else
      parallelBlocks(w, first, last, 1, groups);
  }
}

// Chebyshev acceleration (SolverSettings::chebyshevRho; Wang 2015, "A Chebyshev semi-iterative
// approach for accelerating projective and position-based dynamics"). The multipliers move
// with the positions: pushing the positions on alone changes what XPBD converges to (the
// cantilever's converged tip drop fell from 31 to 22 mm). The last iterate is never pushed,
// so a substep ends on a plain sweep (pushing it made the swing at 1 x 2 blow up).
class Chebyshev {
 public:
  static constexpr int kFirst = 4;  // the first iterate pushed on (Wang's S; from the 2nd, 10 stress rows failed)

  explicit Chebyshev(WorldState& w) : w_(w) {
    // Not with the global step: its blocks' multipliers and corrections would not move with
    // the positions (not yet measured with them pushed too).
    on_ = w.solver.chebyshevRho > 0 && w.solver.iterations > kFirst && !w.globalStep.active();
    if (!on_) return;
    for (int slot = 0; slot < 2; ++slot) {
      w.chebyshevPositions[slot].resize(w.particles.size());
      for (int q = 0; q < 4; ++q) w.chebyshevLambda[slot][q].resize(lambdas()[q]->size());
    }
  }

  // Before iteration `it`: the iterate the iterations so far left becomes x_it (the last one,
  // which no iteration follows, is never seen here). x_it is kept only where a push two
  // iterations on reads it, so a substep pays a pass for each iteration that pushes or keeps.
  void iterate(int it) {
    if (!on_ || it < kFirst - 2) return;
    const float rho2 = w_.solver.chebyshevRho * w_.solver.chebyshevRho;
    const bool push = it >= kFirst, keep = it + 2 < w_.solver.iterations;
    if (!push && !keep) return;
    if (push) omega_ = it == kFirst ? 2.0f / (2.0f - rho2) : 4.0f / (4.0f - rho2 * omega_);
    // Slot (it % 2) holds x_{it-2}; x_it replaces it.
    std::vector<Vec3f>& older = w_.chebyshevPositions[it % 2];
    ParticleStore& ps = w_.particles;
    const float omega = omega_;
    forRange(w_, ps.size(), [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        if (push && ps.inverseMass(i) != 0.0f) ps.p(i) = omega * (ps.p(i) - older[i]) + older[i];
        if (keep) older[i] = ps.p(i);
      }
    });
    for (int q = 0; q < 4; ++q) {
      std::vector<float>& lambda = *lambdas()[q];
      std::vector<float>& olderLambda = w_.chebyshevLambda[it % 2][q];
      forRange(w_, lambda.size(), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
          if (push) lambda[i] = omega * (lambda[i] - olderLambda[i]) + olderLambda[i];
          if (keep) olderLambda[i] = lambda[i];
        }
      });
    }
  }

 private:
  std::array<std::vector<float>*, 4> lambdas() {
    return {&w_.edges.lambda, &w_.stencils.lambdaX, &w_.stencils.lambdaY, &w_.stencils.lambdaZ};
  }
  WorldState& w_;
  bool on_ = false;
  float omega_ = 1.0f;
};

// The adaptive substeps' measure: max |L'/L - 1| over rigid edges with a free end
// (compliant edges stretch by design, unless plain PBD solves them rigid; an edge between
// two pinned or driven particles is not the solver's to hold). A maximum per block of edges,
// then over the blocks (NaN wins): the same value at any thread count.
static float maxEdgeStrain(WorldState& w) {
  constexpr size_t kEdgesPerBlock = 4096;
  const EdgeStore& es = w.edges;
  const size_t blocks = (es.size() + kEdgesPerBlock - 1) / kEdgesPerBlock;
  w.strainScratch.assign(blocks, 0.0f);
  const ParticleStore& ps = w.particles;
  const bool rigid = w.solver.method == SolverMethod::kPbd;
  const auto measure = [&](size_t firstBlock, size_t lastBlock) {
    for (size_t k = firstBlock; k < lastBlock; ++k)
      w.strainScratch[k] = maxStrainOf(es, ps, k * kEdgesPerBlock, std::min(es.size(), (k + 1) * kEdgesPerBlock), rigid);
  };
  if (es.size() < WorldState::kParallelThreshold)
    measure(0, blocks);
  else
    parallelBlocks(w, 0, blocks, 1, measure);
  float worst = 0;
  for (float s : w.strainScratch)
    if (!(s <= worst)) worst = s;
  return worst;
}

// The step's starting state into w.stepStart, and back: adaptive substeps take a step again
// from it when it ends too strained. Byte copies of the snapshot's arrays but the keyframes,
// which no step changes (the buffer keeps its capacity: no allocation after the first step).
static void saveStepStart(WorldState& w) {
  w.stepStart.clear();
  const auto append = [&](const void* p, size_t n) {
    const size_t at = w.stepStart.size();
    w.stepStart.resize(at + n);
    if (n) std::memcpy(w.stepStart.data() + at, p, n);
  };
  append(&w.time, sizeof w.time);
  const auto array = [&](const auto& v) { append(v.data(), v.size() * sizeof(v[0])); };
  forEachDynamicArray(w, array, [](const auto&) {});
}

static void restoreStepStart(WorldState& w) {
  size_t at = 0;
  const auto take = [&](void* p, size_t n) {
    if (n) std::memcpy(p, w.stepStart.data() + at, n);
    at += n;
  };
  take(&w.time, sizeof w.time);
  const auto array = [&](auto&& v) { take(v.data(), v.size() * sizeof(v[0])); };
  forEachDynamicArray(w, array, [](const auto&) {});
}

// A step with adaptive substeps (SolverSettings); returns the count it took, and the profile
// sums every try. The step is taken at the count the last one settled on; if it ends
// strained past the limit, it is taken again from its start with twice the substeps, up to
// the most, for as long as doubling cuts the strain by a tenth or more; where a doubling
// stops helping and no driver moves, the most is tried once (below). A strain that finer
// steps do not reduce (a handle pulling the sheet beyond its reach) is not the time step's,
// and finer steps only shake it harder: the step is taken once more at the count that did as
// well, and the steps after it hold that count, trying no more, until one ends under the
// limit. A step under a quarter of the limit lets the next take half.
static void substep(WorldState& w, float h);

// Do keyframes move anything between t0 and t1 (the offsets at the ends differ, or a key in
// between leaves them)?
static bool keysMove(const std::vector<KeyframeF>& keys, double t0, double t1) {
  const Vec3f start = evaluateKeys(keys, t0);
  if (evaluateKeys(keys, t1) != start) return true;
  return std::any_of(keys.begin(), keys.end(), [&](const KeyframeF& k) { return k.time > t0 && k.time < t1 && k.offset != start; });
}

// Does a handle or a box move between t0 and t1? Only a moving driver can put energy into a
// scene: gravity, pins, static boxes, friction and a resting handle that lets go add none.
static bool driversMove(const WorldState& w, double t0, double t1) {
  for (const HandleState& h : w.handles)
    if (h.driving && keysMove(h.keys, t0, std::min(t1, h.release))) return true;
  for (const BoxRecord& b : w.boxRecords)
    if (keysMove(b.keys, t0, t1)) return true;
  return false;
}

// A sheet's kinetic, gravitational and compliant edges' stretch energy (J), summed in double
// in a fixed order. A handle's particles count with the masses it gives back when it lets go,
// held or not, so the sum covers the same particles at a step's start and end whenever the
// handle lets go. Plain PBD projects every edge whole, whatever its compliance: its edges store
// nothing. Bending energy is left out: the quadratic model's bending vector grows with
// in-plane strain too, and a strained sheet reads as holding hundreds of times its
// mechanical energy there (random scene 785: 0.34 J against 0.0015), which a bound that
// counted it would let the snap turn into motion.
static double boundedEnergy(const WorldState& w, const SheetRecord& sheet) {
  const ParticleStore& ps = w.particles;
  const uint32_t begin = sheet.particleBegin, end = sheet.particleBegin + sheet.particleCount;
  const Vec3d g = w.gravity.cast<double>();
  double e = 0;
  const auto add = [&](uint32_t i, float inverseMass) {
    e += (0.5 * ps.velocity[i].cast<double>().squaredNorm() - ps.position[i].cast<double>().dot(g)) / double(inverseMass);
  };
  for (uint32_t i = begin; i < end; ++i)
    if (ps.inverseMass(i) > 0) add(i, ps.inverseMass(i));
  for (const HandleState& h : w.handles)
    if (h.driving)
      for (size_t k = 0; k < h.particles.size(); ++k)
        if (h.particles[k] >= begin && h.particles[k] < end && h.releasedInverseMass[k] > 0)
          add(h.particles[k], h.releasedInverseMass[k]);
  if (w.solver.method == SolverMethod::kPbd || !w.edges.compliant()) return e;
  for (size_t k = 0; k < w.edges.size(); ++k) {
    const auto [a, b] = w.edges.particles[k];
    if (a < begin || a >= end || !(w.edges.compliance[k] > 0)) continue;
    const double stretch = (ps.position[a].cast<double>() - ps.position[b].cast<double>()).norm() - w.edges.restLength[k];
    e += 0.5 * stretch * stretch / double(w.edges.compliance[k]);
  }
  return e;
}

static void saveStepStartEnergy(WorldState& w) {
  w.stepStartEnergy.resize(w.sheets.size());
  for (size_t k = 0; k < w.sheets.size(); ++k) w.stepStartEnergy[k] = boundedEnergy(w, w.sheets[k]);
}

// A finer solve holds the edges closer to their length than the coarser one before it, so
// where a raise follows strained steps the sag they left snaps back, and that motion is
// energy no force put in. A step taken above the set count with no driver moving may not
// leave a sheet with more energy than it started with, and its free particles' velocities are
// scaled down until it does not. A sheet nothing holds (no pinned or driven particle) keeps
// its rigid motion, the velocity of its centre of mass and its spin (omega = I^-1 L), since
// the snap is deformation and its momentum and angular momentum are conserved: a falling
// sheet falls as fast. A held sheet's momentum is the pins', and all of its motion is scaled.
// Where even no motion left would not do (the snap lifted the sheet), the scaled part stops;
// and if the sheet touched a box in the step, which can change its momentum, its rigid
// motion is then scaled by what is left (a sheet landing flat on a floor at 8 substeps with
// Chebyshev acceleration bounced off it, 3.8e-4 J above its start: random scene 31 with
// adaptive substeps, under pbd).
static void boundRaisedStepEnergy(WorldState& w) {
  ParticleStore& ps = w.particles;
  for (size_t k = 0; k < w.sheets.size(); ++k) {
    const SheetRecord& sheet = w.sheets[k];
    const double excess = boundedEnergy(w, sheet) - w.stepStartEnergy[k];
    if (!(excess > 0)) continue;
    const uint32_t begin = sheet.particleBegin, end = sheet.particleBegin + sheet.particleCount;
    double mass = 0;
    bool held = false;
    Vec3d centre = Vec3d::Zero(), momentum = Vec3d::Zero();
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) {
        held = true;
        continue;
      }
      const double m = 1.0 / double(ps.inverseMass(i));
      mass += m;
      centre += m * ps.position[i].cast<double>();
      momentum += m * ps.velocity[i].cast<double>();
    }
    if (!(mass > 0)) continue;
    if (held) momentum.setZero();
    centre /= mass;
    const Vec3d velocity = momentum / mass;
    Vec3d spin = Vec3d::Zero();  // angular momentum about the centre
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
    double kinetic = 0;
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) continue;
      const double m = 1.0 / double(ps.inverseMass(i));
      const Vec3d r = ps.position[i].cast<double>() - centre, v = ps.velocity[i].cast<double>();
      kinetic += 0.5 * m * v.squaredNorm();
      if (held) continue;
      spin += m * r.cross(v);
      inertia += m * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
    }
    // A sheet too thin in some direction to spin about it (a line of free particles) keeps
    // only its centre's motion.
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(inertia);
    const Vec3d omega = !held && lu.rank() == 3 ? Vec3d(lu.solve(spin)) : Vec3d::Zero();
    const double rigidKinetic = 0.5 * mass * velocity.squaredNorm() + 0.5 * omega.dot(spin);
    const double deformation = kinetic - rigidKinetic;
    const double scale = deformation > excess ? std::sqrt((deformation - excess) / deformation) : 0.0;
    const double left = excess - deformation;  // over what stopping the deformation removes
    double rigidScale = 1.0;
    if (left > 0 && k < w.touchedBox.size() && w.touchedBox[k])
      rigidScale = rigidKinetic > left ? std::sqrt((rigidKinetic - left) / rigidKinetic) : 0.0;
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) continue;
      const Vec3d rigid = velocity + omega.cross(ps.position[i].cast<double>() - centre);
      ps.velocity[i] = (rigidScale * rigid + scale * (ps.velocity[i].cast<double>() - rigid)).cast<float>();
    }
    w.profile.energyBounded = true;
  }
}

static int adaptiveStep(WorldState& w, float dt) {
  const SolverSettings& solver = w.solver;
  const int most = int(std::min<int64_t>(int64_t(solver.substeps) * solver.maxSubstepFactor, INT32_MAX));
  int n = std::clamp(w.substepsNow, solver.substeps, most);
  const auto take = [&] {
    w.touchedBox.assign(w.sheets.size(), 0);
    for (int s = 0; s < n; ++s) substep(w, dt / float(n));
    return maxEdgeStrain(w);
  };
  const bool closed = !driversMove(w, w.time, w.time + dt);
  bool startEnergySaved = closed && n > solver.substeps;
  if (startEnergySaved) saveStepStartEnergy(w);
  saveStepStart(w);
  float strain = take();
  const float first = strain;
  const auto retry = [&] {
    restoreStepStart(w);
    ++w.profile.retries;
    if (closed && !startEnergySaved) {
      saveStepStartEnergy(w);
      startEnergySaved = true;
    }
  };
  for (float before = INFINITY; !(strain <= solver.strainLimit) && !w.substepsHeld && n < most;) {
    retry();
    if (strain > 0.9f * before) {  // doubling cut the strain by under a tenth
      const int previous = n / 2;
      // An impact converges slowly at first (a sheet dropped on a post: 2 substeps cut its
      // strain 2% below 1, 16 cut it 70%), so the most is tried once before giving up; but
      // only where no driver moves and the energy bound holds what the raise would add (a
      // handle pulling a sheet beyond reach gains energy at the most: 3 of the 200 random
      // scenes gained more than the stress suite allows).
      if (closed) {
        n = most;
        strain = take();
        if (strain <= 0.9f * first) break;
        retry();
      }
      n = previous;  // no count helps: back to the one that did as well, and hold it
      w.substepsHeld = 1;
      strain = take();
      break;
    }
    before = strain;
    n = int(std::min<int64_t>(2 * int64_t(n), most));
    strain = take();
  }
  if (closed && n > solver.substeps) boundRaisedStepEnergy(w);
  if (strain <= solver.strainLimit) w.substepsHeld = 0;
  w.substepsNow = strain < 0.25f * solver.strainLimit ? std::max(n / 2, solver.substeps) : n;
  return n;
}

// Milliseconds since `since`, restarting it: the stages of a substep in turn.
static double lap(std::chrono::steady_clock::time_point& since) {
  const auto now = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - since).count();
  since = now;
  return ms;
}

// The last box pass of a substep (see substep) over the particles forEachParticle names:
// it calls visit(i, radius) for each, i free and radius its sheet's half-thickness. Contacts
// are found box by box (the same order as findBoxContacts' for one sheet) and solved without
// friction.
template <class ForEachParticle>
static void pushOutOfBoxes(WorldState& w, ForEachParticle&& forEachParticle) {
  w.contacts.clear();
  for (uint32_t b = 0; b < w.boxes.size(); ++b)
    forEachParticle([&](uint32_t i, float radius) {
      findBoxContact(w.particles, i, w.boxes[b], b, w.boxes[b].min, w.boxes[b].max, radius, 0.0f, w.contacts);
    });
  solveBoxContacts(w.particles, w.contacts, w.boxes);
  // The solve or the strain cap dragged these particles into a box: their sheets touched it
  // (boundRaisedStepEnergy).
  if (!w.touchedBox.empty())
    for (const BoxContact& c : w.contacts)
      if (const uint32_t k = sheetOfParticle(w, c.particle); k < w.touchedBox.size()) w.touchedBox[k] = 1;
}

// The strain cap's scratch (StrainCapScratch), built on its first use after a bake (which
// clears it).
static void buildStrainCapScratch(WorldState& w) {
  StrainCapScratch& cap = w.strainCap;
  const size_t n = w.particles.size();
  cap.edgeStart.assign(n + 1, 0);
  for (const auto& [a, b] : w.edges.particles) ++cap.edgeStart[a + 1], ++cap.edgeStart[b + 1];
  for (size_t i = 0; i < n; ++i) cap.edgeStart[i + 1] += cap.edgeStart[i];
  cap.edgesOf.resize(cap.edgeStart[n]);
  std::vector<uint32_t> next(cap.edgeStart.begin(), cap.edgeStart.end() - 1);
  for (uint32_t e = 0; e < w.edges.size(); ++e)
    for (uint32_t i : w.edges.particles[e]) cap.edgesOf[next[i]++] = e;
  cap.pending.assign((w.edges.size() + 63) / 64, 0);
  cap.boxRadius.assign(n, -1.0f);
  for (const SheetRecord& s : w.sheets)
    if (s.systems & kSystemBoxCollision)
      std::fill_n(cap.boxRadius.begin() + s.particleBegin, s.particleCount, 0.5f * s.material.thickness);
  cap.particleMark.assign(n, 0);
  cap.pass = 0;
}

// The strain cap's passes after a substep's iterations (see substep); returns whether any ran
// (each ends with the last box pass). Serial, in a fixed order: the same bits at any thread count.
template <class BoxPass>
static bool capStrain(WorldState& w, BoxPass&& lastBoxPass) {
  ParticleStore& ps = w.particles;
  const EdgeStore& es = w.edges;
  StrainCapScratch& cap = w.strainCap;
  if (!cap.built()) buildStrainCapScratch(w);
  const bool rigid = w.solver.method == SolverMethod::kPbd;
  const float limit = w.solver.strainCap;
  // Marks with a new pass number; on the rare wrap-around, clears them.
  const auto nextPass = [&] {
    if (++cap.pass == 0) {
      std::fill(cap.particleMark.begin(), cap.particleMark.end(), 0);
      cap.pass = 1;
    }
  };
  const auto moved = [&](uint32_t i) {
    if (ps.inverseMass(i) != 0 && cap.particleMark[i] != cap.pass) {
      cap.particleMark[i] = cap.pass;
      cap.moved.push_back(i);
    }
  };
  float excess = 0;  // this pass's, summed (m)
  // Caps edge e; whether it was projected.
  const auto project = [&](size_t e) {
    const float x = capEdge(es, ps, e, limit, rigid);
    if (!(x > 0)) return false;
    excess += x;
    moved(es.particles[e][0]);
    moved(es.particles[e][1]);
    return true;
  };
  // The self-contacts at a particle this pass moved, in order; what they move counts as moved.
  // (Each pass reads every contact's four marks.)
  const auto selfContacts = [&] {
    for (SelfContact& c : w.selfContacts) {
      bool touched = false;
      for (uint32_t i : c.particles) touched |= cap.particleMark[i] == cap.pass;
      if (touched && solveSelfContact(ps, c))
        for (uint32_t i : c.particles) moved(i);
    }
  };

  float before = INFINITY;
  size_t visits = 0;
  bool ran = false;
  for (size_t pass = 0; pass < WorldState::kStrainCapPasses && visits < WorldState::kStrainCapEdgeVisits; ++pass) {
    const bool reverse = pass % 2 == 1;
    // A pass visits everything at first, and after one that moved a quarter of the particles
    // or more (gathering their edges cost more than visiting all: 1.25x the step of a small
    // sheet strained all over, docs/solver.md, "Strain cap").
    const bool full = !w.strainCapActiveSet || pass == 0 || cap.moved.size() * 4 >= ps.size();
    nextPass();
    excess = 0;
    if (full) {
      cap.moved.clear();
      const size_t n = es.size();
      for (size_t k = 0; k < n; ++k) project(reverse ? n - 1 - k : k);
      visits += n;
    } else {
      // The edges at the particles the last pass moved, then those at the particles this one
      // moves that come later in its order, taken in that order from a bitmap of the edges left
      // to visit. An edge neither end of which has moved since its last visit would not be
      // projected, so this pass projects what a pass over every edge would (docs/solver.md, "Strain
      // cap" says when the bits differ; tested). Reading the bitmap costs a word per 64 edges.
      const auto later = [reverse](uint32_t x, uint32_t y) { return reverse ? x < y : x > y; };  // x after y
      const auto mark = [&](uint32_t e) { cap.pending[e >> 6] |= uint64_t(1) << (e & 63); };
      for (uint32_t i : cap.moved)
        for (uint32_t k = cap.edgeStart[i]; k < cap.edgeStart[i + 1]; ++k) mark(cap.edgesOf[k]);
      cap.moved.clear();
      const auto visit = [&](uint32_t e) {
        ++visits;
        if (!project(e)) return;
        for (const uint32_t i : es.particles[e])
          for (uint32_t k = cap.edgeStart[i]; k < cap.edgeStart[i + 1]; ++k)
            if (const uint32_t f = cap.edgesOf[k]; later(f, e)) mark(f);
      };
      // Each word is read again after a visit, which may have marked a later edge in it.
      const size_t words = cap.pending.size();
      for (size_t k = 0; k < words; ++k) {
        const size_t word = reverse ? words - 1 - k : k;
        while (const uint64_t bits = cap.pending[word]) {
          const int bit = reverse ? 63 - std::countl_zero(bits) : std::countr_zero(bits);
          cap.pending[word] = bits & ~(uint64_t(1) << bit);
          visit(uint32_t(word * 64 + size_t(bit)));
        }
      }
    }
    if (!(excess > 0)) break;
    selfContacts();
    visits += w.selfContacts.size();  // each read counts against the budget too
    if (full) {
      lastBoxPass();
      for (const BoxContact& c : w.contacts) moved(c.particle);
    } else {  // the last box pass over the particles moved
      pushOutOfBoxes(w, [&](auto&& visit) {
        for (uint32_t i : cap.moved)
          if (const float radius = cap.boxRadius[i]; radius >= 0) visit(i, radius);
      });
    }
    ++w.profile.strainCapPasses;
    ran = true;
    if (!(excess < 2 * before)) break;
    before = excess;
  }
  return ran;
}

// One substep of DESIGN 1.1.
static void substep(WorldState& w, float h) {
  const double tEnd = w.time + h;
  const float invH2 = 1.0f / (h * h);
  ParticleStore& ps = w.particles;
  StepProfile& prof = w.profile;
  auto clock = std::chrono::steady_clock::now();

  // 1. Kinematics.
  for (size_t b = 0; b < w.boxes.size(); ++b) {
    const Vec3f offset = evaluateKeys(w.boxRecords[b].keys, tEnd);
    const Vec3f newMin = w.boxRecords[b].restMin + offset;
    w.boxes[b].displacement = newMin - w.boxes[b].min;
    w.boxes[b].min = newMin;
    w.boxes[b].max = w.boxRecords[b].restMax + offset;
  }
  if (!w.handles.empty()) driveHandles(ps, w.handles, tEnd);
  prof.kinematicsMs += lap(clock);

  // 2. Predict.
  forRange(w, ps.size(), [&](size_t b, size_t e) { predictParticles(ps, b, e, w.gravity, h); });
  prof.predictMs += lap(clock);

  // 3. Collide.
  w.contacts.clear();
  if (!w.boxes.empty())
    for (size_t k = 0; k < w.sheets.size(); ++k) {
      const SheetRecord& s = w.sheets[k];
      if (!(s.systems & kSystemBoxCollision)) continue;
      const size_t before = w.contacts.size();
      findBoxContacts(ps, s.particleBegin, s.particleBegin + s.particleCount, w.boxes,
                      s.material.collisionThickness, 0.5f * s.material.thickness, s.material.friction, w.contacts);
      if (w.contacts.size() > before && k < w.touchedBox.size()) w.touchedBox[k] = 1;
      ++prof.boxCollisionPasses;
    }
  prof.boxContacts = w.contacts.size();
  if (prof.boxCollisionPasses > 0) prof.boxCollisionMs += lap(clock);  // a skipped stage's time goes to the next
  w.selfContacts.clear();
  for (const SheetRecord& s : w.sheets)
    if (s.systems & kSystemSelfCollision) {
      findSelfContacts(ps, s.selfCollision, s.material.collisionThickness, s.material.friction, h,
                       s.systems & kSystemSelfCollisionEdges, w.selfContacts);
      ++prof.selfCollisionPasses;
    }
  prof.selfContacts = w.selfContacts.size();
  if (prof.selfCollisionPasses > 0) prof.selfCollisionMs += lap(clock);

  // 4. Solve: stretch colours, bend colours, contacts; multipliers start at zero.
  std::fill(w.edges.lambda.begin(), w.edges.lambda.end(), 0.0f);
  std::fill(w.stencils.lambdaX.begin(), w.stencils.lambdaX.end(), 0.0f);
  std::fill(w.stencils.lambdaY.begin(), w.stencils.lambdaY.end(), 0.0f);
  std::fill(w.stencils.lambdaZ.begin(), w.stencils.lambdaZ.end(), 0.0f);
  // XPBD's alpha~ = alpha / h^2; plain PBD has no compliance (alpha~ = 0: every projection is
  // complete, and the multipliers, though summed, never feed back).
  const float complianceScale = w.solver.method == SolverMethod::kPbd ? 0.0f : invH2;
  GlobalStep& global = w.globalStep;
  if (global.active()) beginGlobalSubstep(global, ps, w.edges, w.stencils, h);
  Chebyshev chebyshev(w);
  for (int it = 0; it < w.solver.iterations; ++it) {
    chebyshev.iterate(it);
    // Bending first: at 1 x 2 the cantilever's drop depends least on the mesh this way; at
    // larger budgets the order changes little (docs/global_step.md).
    if (global.active()) {
      solveBendingBlock(global, w.stencils, ps);
      solveTensionBlock(global, w.edges, ps);
    }
    solveAllTethers(w);
    if (w.solver.method == SolverMethod::kJacobi) {
      Vec3f* delta = w.jacobiDelta.data();
      const float omega = w.solver.relaxation;
      forRange(w, w.edges.size(), [&](size_t b, size_t e) { jacobiStretchCorrections(w.edges, ps, b, e, invH2, delta); });
      forRange(w, ps.size(), [&](size_t b, size_t e) { jacobiApply(ps, w.stretchAdjacency, delta, b, e, omega); });
      forRange(w, sweptEnd(w.bendSweep), [&](size_t b, size_t e) { jacobiBendCorrections(w.stencils, ps, b, e, invH2, delta); });
      forRange(w, ps.size(), [&](size_t b, size_t e) { jacobiApply(ps, w.bendAdjacency, delta, b, e, omega); });
      if (!w.selfContacts.empty()) solveSelfContacts(ps, w.selfContacts);
      if (!w.contacts.empty()) solveBoxContacts(ps, w.contacts, w.boxes);
      continue;
    }
    sweep(w, w.stretchSweep, [&](size_t b, size_t e, bool independent) {
      if (independent && w.useAvx2)
        solveStretchAvx2(w.edges, ps, b, e, complianceScale);
      else
        solveStretch(w.edges, ps, b, e, complianceScale);
    });
    sweep(w, w.bendSweep, [&](size_t b, size_t e, bool independent) {
      if (w.stencils.hasRestState())
        solveBendingWithRest(w.stencils, ps, b, e, complianceScale);
      else if (independent && w.useAvx2)
        solveBendingAvx2(w.stencils, ps, b, e, complianceScale);
      else
        solveBending(w.stencils, ps, b, e, complianceScale);
    });
    if (const SweepRanges& r = w.stretchSweep; r.hasLate)  // slivers' edges (bake)
      solveStretch(w.edges, ps, r.start[r.lateRange()], r.start[r.lateRange() + 1], complianceScale);
    if (!w.selfContacts.empty()) solveSelfContacts(ps, w.selfContacts);
    if (!w.contacts.empty()) solveBoxContacts(ps, w.contacts, w.boxes);
  }
  // Contacts come from the predicted positions, so the solve can still drag a particle that
  // had none into a box (the stress suite's swing: 0.56 mm deep). One last pass finds those
  // and pushes them out along the face they crossed, without friction.
  const auto lastBoxPass = [&] {
    if (prof.boxCollisionPasses == 0) return;
    pushOutOfBoxes(w, [&](auto&& visit) {
      for (const SheetRecord& s : w.sheets)
        if (s.systems & kSystemBoxCollision)
          for (uint32_t i = s.particleBegin; i < s.particleBegin + s.particleCount; ++i)
            if (ps.inverseMass(i) != 0.0f) visit(i, 0.5f * s.material.thickness);
    });
  };
  // The strain cap (SolverSettings::strainCap). Each pass ends with the self-contacts and the
  // last box pass, or the cap would pull layers through each other and particles into boxes.
  // The box pass has no friction, since held against a box face a particle would keep the
  // stretch it came with; the self-contacts keep theirs (not measured without). Alternating the
  // order (forwards and back through the edge store: for colored-gs, through its bands and
  // colours) lets a correction travel both ways. Where the contacts undo it, the excess can grow
  // back: the cap gives up once a pass ends with twice the one before. (Stopping once a pass
  // cut it by less than a twentieth, or made no new low in 8 passes, left the stress suite's
  // swing at 1 x 2 peaking at 3.2 and 1.05: the excess is not monotone while a correction
  // travels.) The first pass visits every edge and every particle's boxes; later ones, mostly,
  // the edges at the particles moved since (capStrain).
  bool boxed = false;  // the last pass ended with the box pass
  if (w.solver.strainCap > 0 && w.edges.size() <= WorldState::kStrainCapEdges)
    boxed = capStrain(w, lastBoxPass);
  if (!boxed) lastBoxPass();

  prof.solveMs += lap(clock);

  // 5. Update velocities and positions.
  forRange(w, ps.size(), [&](size_t b, size_t e) { updateParticles(ps, b, e, h, w.solver.damping); });
  prof.updateMs += lap(clock);

  // 6. Plasticity, then damage.
  // (A plastic sheet with bending off has no stencils, and then no rest state.)
  if (w.anyPlasticity && w.stencils.hasRestState()) {
    forRange(w, w.stencils.size(),
             [&](size_t b, size_t e) { applyPlasticity(w.stencils, ps, w.plasticMaterials, b, e); });
    const auto& increment = w.stencils.plasticIncrement;
    prof.plasticEvents += std::count_if(increment.begin(), increment.end(), [](float d) { return d > 0; });
  }
  if (w.anyDamage && w.stencils.hasRestState())
    forRange(w, w.stencils.size(), [&](size_t b, size_t e) { applyDamage(w.stencils, w.plasticMaterials, b, e); });
  if ((w.anyPlasticity || w.anyDamage) && w.stencils.hasRestState()) {
    ++prof.plasticityPasses;
    prof.plasticityMs += lap(clock);
  }
  w.time = tEnd;
}

Status World::step(float dt) {
  WorldState& w = *state_;
  if (!std::isfinite(dt) || dt <= 0) return invalid("step dt must be positive and finite (s)");
  if (w.health.nonFinite) {
    ++w.health.refusedSteps;
    return Status::error(StatusCode::kNonFinite, "the world became non-finite at t = " + std::to_string(w.health.time) +
                                                     " s; restore a snapshot to go on");
  }
  if (w.needsBake) bake(w);
  w.profile = {};
  auto run = [&] {
    if (w.solver.maxSubstepFactor == 1) {
      w.profile.substeps = w.solver.substeps;
      for (int s = 0; s < w.solver.substeps; ++s) substep(w, dt / float(w.solver.substeps));
    } else {
      w.profile.substeps = adaptiveStep(w, dt);
    }
  };
  if (w.arena)
    w.arena->execute(run);
  else
    run();
  // A non-finite value stops the world (WorldHealth); the error names the first such particle.
  const ParticleStore& ps = w.particles;
  size_t first = ps.size();
  for (size_t i = ps.size(); i-- > 0;)
    if (!ps.position[i].allFinite()) first = i, ++w.health.nonFiniteParticles;
  if (first == ps.size()) return Status::success();
  w.health.nonFinite = true;
  w.health.time = w.time;
  std::string where = "particle " + std::to_string(first);
  for (size_t s = 0; s < w.sheets.size(); ++s) {
    const SheetRecord& sheet = w.sheets[s];
    if (first < sheet.particleBegin || first >= sheet.particleBegin + sheet.particleCount) continue;
    const uint32_t slot = uint32_t(first - sheet.particleBegin);  // named in the caller's numbering
    const uint32_t local = sheet.originalOf.empty() ? slot : sheet.originalOf[slot];
    const auto id = std::find(w.sheetIds.dense.begin(), w.sheetIds.dense.end(), uint32_t(s));  // its SheetId.index
    where = "particle " + std::to_string(local) + " of sheet " + std::to_string(id - w.sheetIds.dense.begin());
  }
  return Status::error(StatusCode::kNonFinite, where + " became non-finite (" +
                                                   std::to_string(w.health.nonFiniteParticles) + " particles)");
}

WorldHealth World::health() const { return state_->health; }

double World::time() const { return state_->time; }
StepProfile World::lastStepProfile() const { return state_->profile; }

WorldInfo World::info() const {
  WorldState& w = *state_;
  if (w.needsBake) bake(w);  // colour counts are part of the world's description
  WorldInfo i;
  i.particles = w.particles.size();
  i.edges = w.edges.size();
  i.stencils = w.stencils.size();
  i.stretchColours = w.stretchSweep.colours;
  i.bendColours = w.bendSweep.colours;
  i.stretchColourBound = w.stretchSweep.lowerBound;
  i.bendColourBound = w.bendSweep.lowerBound;
  const auto overflow = [](const SweepRanges& r) -> size_t { return r.hasOverflow ? r.count(r.overflowRange()) : 0; };
  i.stretchOverflow = overflow(w.stretchSweep);
  i.bendOverflow = overflow(w.bendSweep);
  i.stretchLate = w.stretchSweep.hasLate ? w.stretchSweep.count(w.stretchSweep.lateRange()) : 0;
  const auto sizes = [&](const SweepRanges& r) {  // summed over bands, then the overflow, then the late set
    std::vector<uint32_t> out(r.colours, 0);
    for (int slot = 0; slot < r.bands; ++slot)
      for (int k = 0; k < r.colours; ++k) out[k] += r.count(r.range(slot, k));
    if (r.hasOverflow) out.push_back(r.count(r.overflowRange()));
    if (r.hasLate) out.push_back(r.count(r.lateRange()));
    return out;
  };
  i.stretchColourSizes = sizes(w.stretchSweep);
  i.bendColourSizes = sizes(w.bendSweep);
  i.threads = w.threads;
  i.globalSolve = w.globalStep.active() ? w.solver.global : GlobalSolve::kOff;
  i.globalFactorizations = w.globalStep.factorizations;
  return i;
}

size_t World::particleCount(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? s->particleCount : 0;
}

size_t World::triangleCount(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? s->triangles.size() : 0;
}

static Status copyField(const WorldState& w, SheetId id, const std::vector<Vec3f>& field, std::span<Vec3> out) {
  const SheetRecord* s = findSheet(w, id);
  if (!s) return Status::error(StatusCode::kStaleId, "no such sheet");
  if (out.size() < s->particleCount) return invalid("output buffer is smaller than the sheet's particle count");
  for (uint32_t i = 0; i < s->particleCount; ++i) out[i] = toV(field[s->particleBegin + s->slot(i)]);
  return Status::success();
}

Status World::copyPositions(SheetId id, std::span<Vec3> out) const {
  return copyField(*state_, id, state_->particles.position, out);
}
Status World::copyRestPositions(SheetId id, std::span<Vec3> out) const {
  return copyField(*state_, id, state_->particles.rest, out);
}

Status World::copyTriangles(SheetId id, std::span<std::array<uint32_t, 3>> out) const {
  const SheetRecord* s = findSheet(*state_, id);
  if (!s) return Status::error(StatusCode::kStaleId, "no such sheet");
  if (out.size() < s->triangles.size()) return invalid("output buffer is smaller than the sheet's triangle count");
  for (size_t f = 0; f < s->triangles.size(); ++f)
    for (int k = 0; k < 3; ++k) out[f][k] = s->originalOf.empty() ? s->triangles[f][k] : s->originalOf[s->triangles[f][k]];
  return Status::success();
}

SheetMeasures World::measure(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? measureSheet(*state_, *s) : SheetMeasures{};
}

double World::foldAngleDeg(SheetId id, std::array<float, 4> line) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? probeFoldAngleDeg(state_->particles, *s, line) : std::nan("");
}

int64_t World::selfIntersections(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  if (!s) return 0;
  const auto positions = std::span<const Vec3f>(state_->particles.position).subspan(s->particleBegin, s->particleCount);
  return countSelfIntersections(positions, s->triangles);
}

uint64_t World::stateHash() const { return hashPositions(state_->particles); }

}  // namespace crease
