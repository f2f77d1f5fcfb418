// World's API: settings, threads, the step and the queries (sheets.cpp has the sheets, bodies.cpp
// the boxes, colliders and handles, bake.cpp the bake, substep.cpp the substep).
#include "crease/world.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "crease/tbb_arena.hpp"
#include "engine/src/diagnostics.hpp"
#include "engine/src/world_internal.hpp"
#include "systems/intersection_check.hpp"

namespace crease {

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
