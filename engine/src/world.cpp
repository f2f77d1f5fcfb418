// World's API: settings, threads, boxes, colliders, handles, the step and the queries (sheets.cpp has
// the sheets, bake.cpp the bake, substep.cpp the substep).
#include "crease/world.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "crease/tbb_arena.hpp"
#include "engine/src/diagnostics.hpp"
#include "engine/src/world_internal.hpp"
#include "systems/intersection_check.hpp"
#include "systems/kinematics_system.hpp"

namespace crease {
namespace {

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

}  // namespace

World::World() : state_(std::make_unique<Impl>()) {}
World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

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
  if (toF(g) != state_->gravity) wakeAll(*state_);  // a host may set the same every frame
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
  if (!(s.strainCap >= 0 && s.strainCap < 1)) return invalid("solver strain_cap must be in [0, 1)");
  if (!(s.chebyshevRho >= 0 && s.chebyshevRho < 1)) return invalid("solver chebyshev_rho must be in [0, 1)");
  if (s.global != GlobalSolve::kOff && s.global != GlobalSolve::kDirect) return invalid("unknown solver global");
  if (s.global != GlobalSolve::kOff && s.method == SolverMethod::kPbd)
    return invalid("solver global must be off with method pbd (plain PBD has no compliance for it to honour)");
  if (!(std::isfinite(s.globalStiffness) && s.globalStiffness > 0))
    return invalid("solver global_stiffness must be positive and finite");
  const SolverSettings& old = state_->solver;
  // Every method shares the layout; the global step's cover is part of it.
  if (s.global != old.global || s.globalStiffness != old.globalStiffness ||
      (s.global != GlobalSolve::kOff && s.method != old.method))
    state_->needsBake |= kBakeLayout | kBakePins;
  if (s.method != old.method || s.vectorize != old.vectorize) state_->needsBake |= kBakePins;
  if (s.chebyshevRho == 0) {  // its history is scratch: let it go
    state_->chebyshevPositions = {};
    state_->chebyshevLambda = {};
  }
  if (!(s == old)) wakeAll(*state_);
  state_->solver = s;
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
  WorldState& w = stateOf(world);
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
  wakeAll(w);  // it may have appeared on a sleeping sheet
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
  wakeAll(w);  // a sheet it held up falls
  return Status::success();
}

// Two keys, from now (what `current` is) to `seconds` later: a motion the host steers.
static std::vector<KeyframeF> keysTo(double now, const Vec3f& current, const Vec3f& target, float seconds) {
  return {{float(now), current}, {float(now + seconds), target}};
}

Status World::setBoxTarget(BoxId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.boxIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("box");
  if (!finite(offset)) return invalid("box target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("box target seconds must be >= 0 and finite");
  BoxRecord& r = w.boxRecords[d];
  r.keys = keysTo(w.time, w.boxes[d].min - r.restMin, toF(offset), seconds);
  return Status::success();
}

// A collider's shape where it was added, checked: an error names the field.
static Status colliderGeometry(const ColliderDesc& d, ColliderGeometry* out) {
  ColliderGeometry g;
  const auto sized = [&](const char* what) -> Status {
    if (!std::isfinite(d.radius) || d.radius <= 0) return invalid(std::string(what) + " radius must be positive and finite (m)");
    return Status::success();
  };
  switch (d.shape) {
    case ColliderShape::kSphere:
      if (!finite(d.center)) return invalid("sphere center must be finite (m)");
      if (Status s = sized("sphere"); !s.ok()) return s;
      g.kind = ColliderKind::kSphere, g.a = toF(d.center), g.radius = d.radius;
      g.lo = g.a.array() - g.radius, g.hi = g.a.array() + g.radius;
      break;
    case ColliderShape::kCapsule:
      if (!finite(d.a) || !finite(d.b)) return invalid("capsule a and b must be finite (m)");
      if (Status s = sized("capsule"); !s.ok()) return s;
      g.kind = ColliderKind::kCapsule, g.a = toF(d.a), g.b = toF(d.b), g.radius = d.radius;
      g.lo = g.a.cwiseMin(g.b).array() - g.radius, g.hi = g.a.cwiseMax(g.b).array() + g.radius;
      break;
    case ColliderShape::kPlane: {
      const Vec3f n = toF(d.normal);
      if (!finite(d.point)) return invalid("plane point must be finite (m)");
      if (!n.allFinite() || !(n.norm() > 0) || !std::isfinite(n.norm())) return invalid("plane normal must be finite and non-zero");
      g.kind = ColliderKind::kPlane, g.a = toF(d.point), g.b = n.normalized();
      g.lo = Vec3f::Constant(-INFINITY), g.hi = Vec3f::Constant(INFINITY);
      break;
    }
    case ColliderShape::kMesh: {
      if (d.vertices.empty() || d.triangles.empty()) return invalid("mesh collider needs vertices and triangles");
      std::vector<Vec3f> v;
      for (size_t k = 0; k < d.vertices.size(); ++k) {
        if (!finite(d.vertices[k])) return invalid("mesh collider vertex " + std::to_string(k) + " must be finite (m)");
        v.push_back(toF(d.vertices[k]));
      }
      for (size_t t = 0; t < d.triangles.size(); ++t) {
        const auto& tri = d.triangles[t];
        for (uint32_t i : tri)
          if (i >= v.size())
            return invalid("mesh collider triangle " + std::to_string(t) + " names vertex " + std::to_string(i) +
                           " (there are " + std::to_string(v.size()) + ")");
        const float area2 = (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]).norm();
        if (!(area2 > 0) || !std::isfinite(area2)) return invalid("mesh collider triangle " + std::to_string(t) + " has no area");
      }
      g.kind = ColliderKind::kMesh;
      g.mesh = std::make_shared<const MeshBvh>(std::move(v), d.triangles);
      g.lo = g.mesh->nodes[0].lo, g.hi = g.mesh->nodes[0].hi;
      break;
    }
    default:
      return invalid("collider shape is not one of sphere, capsule, plane, mesh");
  }
  *out = std::move(g);
  return Status::success();
}

Status World::addCollider(const ColliderDesc& desc, ColliderId* id) {
  WorldState& w = *state_;
  ColliderRecord rec;
  if (Status s = colliderGeometry(desc, &rec.geometry); !s.ok()) return s;
  if (!std::isfinite(desc.friction) || desc.friction < 0) return invalid("collider friction must be non-negative and finite");
  if (Status s = checkKeys(desc.keys, "collider"); !s.ok()) return s;
  rec.keys = toKeys(desc.keys);
  w.colliders.push_back({evaluateKeys(rec.keys, w.time), Vec3f::Zero(), desc.friction});
  w.colliderRecords.push_back(std::move(rec));
  w.colliderTouch.emplace_back();
  wakeAll(w);
  const uint32_t slot = w.colliderIds.add(uint32_t(w.colliders.size() - 1));
  if (id) *id = ColliderId{slot, w.colliderIds.generation[slot]};
  return Status::success();
}

Status World::removeCollider(ColliderId id) {
  WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  w.colliders.erase(w.colliders.begin() + d);
  w.colliderRecords.erase(w.colliderRecords.begin() + d);
  w.colliderTouch.erase(w.colliderTouch.begin() + d);
  w.colliderIds.remove(id.index);
  w.contacts.clear();
  wakeAll(w);
  return Status::success();
}

Status World::setColliderTarget(ColliderId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  if (!finite(offset)) return invalid("collider target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("collider target seconds must be >= 0 and finite");
  w.colliderRecords[d].keys = keysTo(w.time, w.colliders[d].translation, toF(offset), seconds);
  return Status::success();
}

Status World::colliderContact(ColliderId id, ColliderContact* out) const {
  const WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  const ColliderTouch& t = w.colliderTouch[d];
  if (out) *out = {t.particles, {float(t.impulse.x()), float(t.impulse.y()), float(t.impulse.z())}};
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
  for (uint32_t i : h.particles) h.anchor.push_back(desc.offsetsFromRest ? w.particles.rest[i] : w.particles.position[i]);
  h.keys = toKeys(desc.keys);
  h.release = desc.release;
  for (uint32_t i : h.particles) {
    h.releasedInverseMass.push_back(w.particles.inverseMass(i));
    w.particles.setInverseMass(i, 0.0f);  // kinematic while driven
  }
  wakeSheet(w, w.sheetIds.find(desc.sheet.index, desc.sheet.generation));
  w.handles.push_back(std::move(h));  // (tethers skip particles a handle drives)
  const uint32_t slot = w.handleIds.add(uint32_t(w.handles.size() - 1));
  if (id) *id = HandleId{slot, w.handleIds.generation[slot]};
  return Status::success();
}

Status World::removeHandle(HandleId id) {
  WorldState& w = *state_;
  const uint32_t d = w.handleIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("handle");
  const HandleState& h = w.handles[d];
  wakeSheet(w, sheetOfParticle(w, h.particles[0]));
  if (h.driving)
    for (size_t k = 0; k < h.particles.size(); ++k) w.particles.setInverseMass(h.particles[k], h.releasedInverseMass[k]);
  w.handles.erase(w.handles.begin() + d);
  w.handleIds.remove(id.index);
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
  wakeSheet(w, sheetOfParticle(w, h.particles[0]));
  h.keys = keysTo(w.time, evaluateKeys(h.keys, w.time), toF(offset), seconds);
  return Status::success();
}
Status World::step(float dt) {
  WorldState& w = *state_;
  if (!std::isfinite(dt) || dt <= 0) return invalid("step dt must be positive and finite (s)");
  if (w.health.nonFinite) {
    ++w.health.refusedSteps;
    return Status::error(StatusCode::kNonFinite, "the world became non-finite at t = " + std::to_string(w.health.time) +
                                                     " s; restore a snapshot to go on");
  }
  if (w.needsBake) crease::bake(w);
  w.profile = {};
  std::fill(w.colliderTouch.begin(), w.colliderTouch.end(), ColliderTouch{});
  auto run = [&] {
    w.profile.substeps = w.solver.substeps;
    for (int s = 0; s < w.solver.substeps; ++s) substep(w, dt / float(w.solver.substeps));
    updateSleep(w, dt);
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
  if (first == ps.size()) {
    refineSheets(w);
    return Status::success();
  }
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

Status World::wake(SheetId id) {
  WorldState& w = *state_;
  const uint32_t d = w.sheetIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("sheet");
  wakeSheet(w, d);
  return Status::success();
}

Status World::bake() {
  if (state_->needsBake) crease::bake(*state_);
  return Status::success();
}

WorldInfo World::info() const {
  const WorldState& w = *state_;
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

uint64_t World::topologyVersion(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? s->splitPasses.size() : UINT64_MAX;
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

bool World::isValid(SheetId id) const { return state_->sheetIds.find(id.index, id.generation) != IdSlots::kFree; }
bool World::isValid(BoxId id) const { return state_->boxIds.find(id.index, id.generation) != IdSlots::kFree; }
bool World::isValid(HandleId id) const { return state_->handleIds.find(id.index, id.generation) != IdSlots::kFree; }
bool World::isValid(ColliderId id) const { return state_->colliderIds.find(id.index, id.generation) != IdSlots::kFree; }

SheetMeasures World::measure(SheetId id) const {
  if (const SheetRecord* s = findSheet(*state_, id)) return measureSheet(*state_, *s);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  SheetMeasures m;
  m.finite = false;
  for (double* d : {&m.maxEdgeStrain, &m.mostStrainedEdgeStrain, &m.rmsEdgeStrain, &m.bendingEnergy, &m.kineticEnergy,
                    &m.potentialEnergy, &m.totalEnergy, &m.penetration, &m.maxDrop, &m.maxSpeed,
                    &m.maxPlasticCurvature, &m.maxDamage})
    *d = nan;
  m.momentum = m.angularMomentum = {float(nan), float(nan), float(nan)};
  m.plasticStencils = -1;
  m.refinements = -1;
  return m;
}

double World::foldAngleDeg(SheetId id, std::array<float, 4> line) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? probeFoldAngleDeg(state_->particles, *s, line) : std::nan("");
}

double World::creaseOffset(SheetId id, std::array<float, 4> line) const {
  const SheetRecord* s = findSheet(*state_, id);
  return s ? probeCreaseOffset(*state_, uint32_t(s - state_->sheets.data()), line) : std::nan("");
}

int64_t World::selfIntersections(SheetId id) const {
  const SheetRecord* s = findSheet(*state_, id);
  if (!s) return -1;
  const auto positions = std::span<const Vec3f>(state_->particles.position).subspan(s->particleBegin, s->particleCount);
  return countSelfIntersections(positions, s->triangles);
}

uint64_t World::stateHash() const { return hashPositions(state_->particles); }

}  // namespace crease
