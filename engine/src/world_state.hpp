#pragma once
// Internal state of a World: the component stores and the cold per-entity records.
// The engine reaches it through stateOf(world); tests and benchmarks do too (an internal
// header: hosts never see it).
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <tbb/task_arena.h>

#include "crease/world.hpp"
#include "ecs/edge_store.hpp"
#include "engine/src/thread_pool.hpp"
#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"
#include "ecs/tether_store.hpp"
#include "systems/box_collision_system.hpp"
#include "systems/collider_system.hpp"
#include "systems/colouring_system.hpp"
#include "systems/global_step_system.hpp"
#include "systems/jacobi_system.hpp"
#include "systems/kinematics_system.hpp"
#include "systems/plasticity_system.hpp"
#include "systems/self_collision_system.hpp"
#include "systems/tether_system.hpp"

namespace crease {

struct SheetRecord {
  uint32_t particleBegin = 0, particleCount = 0;
  // Particle renumbering for locality (empty: the caller's order is kept). slotOf maps the
  // caller's vertex index to its slot after particleBegin, originalOf the other way.
  std::vector<uint32_t> slotOf, originalOf;
  uint32_t slot(uint32_t local) const { return slotOf.empty() ? local : slotOf[local]; }
  SelfCollisionMesh selfCollision;  // with self-collision only
  std::vector<std::array<uint32_t, 3>> triangles;  // slot indices (the caller's when not renumbered)
  Material material;
  std::vector<float> massScale;  // per slot, empty when every factor is 1
  uint32_t systems = 0;
  float meanEdgeLength = 0;  // m, of the rest mesh
  TetherShape tetherShape;   // the bake's cache
  bool sleeps = true;        // SheetDesc::sleep
  // Refinement (refine.cpp): the settings with their defaults filled in; per triangle, its
  // neighbour across side k (tri[k] -> tri[k + 1]; kNoTriangle on the boundary) and the
  // cosine to its neighbours' normals below which it may ask for a split.
  RefineDesc refine;
  std::vector<std::array<uint32_t, 3>> neighbours;  // with refinement only
  std::vector<float> flatCosine;                    // with refinement only
  // Every split so far, as the side (a, b) of the triangle that was split (slots), and how
  // many each pass made (one pass, one topology version): a snapshot carries them, and
  // restore replays what a world lacks.
  std::vector<std::array<uint32_t, 2>> splitLog;
  std::vector<uint32_t> splitPasses;
  // Whether the solve holds its stretch rigid: an inextensible sheet, or any sheet under plain
  // PBD, which solves every edge rigid whatever its compliance. Such a sheet has tethers and its
  // stencils project Bergou's full vector; the others bend along their normals only, their
  // in-plane stiffness their stretch's alone (projectBendingAlongNormal).
  bool stretchRigid(SolverMethod method) const {
    return (systems & kSystemStretch) && (material.stretchCompliance == 0 || method == SolverMethod::kPbd);
  }
  bool bendsAlongNormal(SolverMethod method) const { return (systems & kSystemStretch) && !stretchRigid(method); }
};

// A sheet's sleep (SheetDesc::sleep, sleep.cpp), index-aligned with the sheets.
struct SheetSleep {
  float stillFor = 0;   // s that every particle has moved slower than WorldState::kSleepSpeed
  uint32_t asleep = 0;  // 1 while asleep
  Vec3f lo = Vec3f::Zero(), hi = Vec3f::Zero();  // its bounds while asleep, grown by its reach
};

struct BoxRecord {
  Vec3f restMin, restMax;  // m
  std::vector<KeyframeF> keys;
};

struct ColliderRecord {
  ColliderGeometry geometry;  // where it was added
  std::vector<KeyframeF> keys;
};

// What a collider did in the current (or last) step: World::colliderContact.
struct ColliderTouch {
  size_t particles = 0;  // in the last substep
  Vec3d impulse = Vec3d::Zero();
};

// Entity ids are a slot and a generation: the slot maps to the entity's place in its dense
// array, and each removal bumps the slot's generation, so an id kept past removal is caught.
struct IdSlots {
  static constexpr uint32_t kFree = UINT32_MAX;
  std::vector<uint32_t> dense, generation;

  // The dense index an id names, or kFree.
  uint32_t find(uint32_t slot, uint32_t gen) const {
    return slot < dense.size() && generation[slot] == gen ? dense[slot] : kFree;
  }
  // Takes the first free slot (or a new one) for dense index d; returns the slot.
  uint32_t add(uint32_t d) {
    for (uint32_t s = 0; s < dense.size(); ++s)
      if (dense[s] == kFree) return dense[s] = d, s;
    dense.push_back(d);
    generation.push_back(0);
    return uint32_t(dense.size() - 1);
  }
  // Frees the slot whose entity was erased from its dense array; later entities move down.
  void remove(uint32_t slot) {
    const uint32_t d = dense[slot];
    dense[slot] = kFree;
    ++generation[slot];
    for (uint32_t& x : dense)
      if (x != kFree && x > d) --x;
  }
};

// A sweep's constraint ranges. Large sheets are cut into bands of consecutive particles, and
// a constraint belongs to the band of its lowest particle (it reaches at most into the next
// band); the store is sorted by band, then colour, so range j * colours + k holds band slot j's
// constraints of colour k, and the serial overflow set comes last. Band slots list the even
// bands first: no two even (or odd) bands share a particle, so each half runs in parallel,
// and a band's particles stay in cache through all its colours. One band = the flat layout.
// The stretch sweep may end with one more range, the late set: edges much shorter than their
// sheet's mean (slivers), solved in order after the bending sweep (see bake). The bending
// sweep's late set is the stencils the global step solves instead: never swept.
struct SweepRanges {
  std::vector<uint32_t> start;  // range r is [start[r], start[r+1])
  int colours = 0;
  bool hasOverflow = false;
  bool hasLate = false;
  int lowerBound = 0;  // the most constraints writing one particle
  int bands = 1, evenBands = 1;  // band slots [0, evenBands) are the even bands

  size_t range(int slot, int colour) const { return size_t(slot) * size_t(colours) + size_t(colour); }
  size_t overflowRange() const { return size_t(bands) * size_t(colours); }
  size_t lateRange() const { return overflowRange() + (hasOverflow ? 1 : 0); }
  uint32_t count(size_t range) const { return start[range + 1] - start[range]; }
};

// The constraints a sweep solves: those before its late set.
inline uint32_t sweptEnd(const SweepRanges& r) { return r.hasLate ? r.start[r.lateRange()] : r.start.back(); }

// The strain cap's bookkeeping (World's substep): which particles each pass moved, and for the
// passes after the first, which visit the edges at those particles, where those edges are.
struct StrainCapScratch {
  std::vector<uint32_t> edgeStart, edgesOf;  // particle i's edges: edgesOf[edgeStart[i], edgeStart[i + 1])
  std::vector<uint32_t> collidingSheet;  // per particle: its sheet's index, or UINT32_MAX without box collision
  std::vector<uint64_t> pending;  // a bit per edge: left to visit in this pass (all clear between passes)
  std::vector<uint32_t> particleMark;  // the pass that last moved it
  std::vector<uint32_t> moved;  // the particles this pass moved
  uint32_t pass = 0;  // a running count, so the marks need no clearing
  bool built() const { return !edgeStart.empty(); }
};

enum BakeFlags : uint8_t {
  kBakeLayout = 1,  // colouring and the stores' order (with the global step's cover)
  kBakePins = 2,    // bending compliance by the clamps, tethers, Jacobi's adjacency, serial's order
};

class WorldState {
 public:
  ParticleStore particles;
  EdgeStore edges;
  StencilStore stencils;
  TetherStore tethers;          // long-range attachments, rebuilt by the bake
  std::vector<uint8_t> pinned;  // 1 = never written by the solver

  std::vector<SheetRecord> sheets;
  std::vector<SheetSleep> sleep;  // index-aligned with sheets
  std::vector<BoxRecord> boxRecords;
  std::vector<BoxState> boxes;      // current box state, index-aligned with boxRecords
  std::vector<ColliderRecord> colliderRecords;
  std::vector<ColliderState> colliders;  // index-aligned with colliderRecords
  std::vector<ColliderTouch> colliderTouch;  // index-aligned too
  std::vector<HandleState> handles;
  std::vector<Contact> contacts;    // with boxes, then colliders (Contact::body); rebuilt every substep
  std::vector<SelfContact> selfContacts;  // rebuilt every substep
  std::vector<PlasticMaterial> plasticMaterials;  // per sheet
  IdSlots sheetIds, boxIds, handleIds, colliderIds;  // id slots of sheets, boxes, handles, colliders
  bool anyPlasticity = false, anyDamage = false;

  Vec3f gravity{0.0f, -9.81f, 0.0f};
  SolverSettings solver;
  StrainCapScratch strainCap;        // built the first time the cap passes again after a bake
  int threads = 1;
  size_t maxParticles = 4'000'000;
  double time = 0.0;
  StepProfile profile;  // of the last step
  WorldHealth health;

  // What the next step (or World::bake) rebuilds first (bake.cpp): the layout when sheets
  // come or go or the global step's cover changes; the pins' part when pins, the method or
  // vectorize change. Handles change neither.
  uint8_t needsBake = kBakeLayout | kBakePins;
  bool useAvx2 = false;  // set by the bake: solver.vectorize and the CPU has AVX2
  SweepRanges stretchSweep, bendSweep;
  GlobalStep globalStep;  // set by the bake when solver.global is on and some sheet is covered
  JacobiAdjacency stretchAdjacency, bendAdjacency;  // jacobi only
  std::vector<uint32_t> meshOrderEdges, meshOrderStencils;  // serial-gs only: its sweeps, store indices
  std::vector<Vec3f> jacobiDelta;                   // jacobi only: per-constraint corrections
  // Chebyshev acceleration only: the two iterates before the current one (slot k % 2 holds
  // iterate k), positions and the multipliers (edges, then the stencils' x, y, z).
  std::array<std::vector<Vec3f>, 2> chebyshevPositions;
  std::array<std::array<std::vector<float>, 4>, 2> chebyshevLambda;
  std::unique_ptr<tbb::task_arena> ownArena;  // sized by setThreads
  std::unique_ptr<ThreadPool> ownPool;        // instead, in CREASE_STD_THREADS builds (TSan)
  tbb::task_arena* arena = nullptr;           // ownArena, the host's, or none
  ParallelFor hostFor;                        // the host's job system, when set

  // A sheet falls asleep once all its particles have moved slower than kSleepSpeed for
  // kSleepSeconds (sleep.cpp).
  static constexpr float kSleepSpeed = 1e-3f;   // m/s
  static constexpr float kSleepSeconds = 1.0f;  // s
  // Sweeps below this many constraints run inline on the calling thread.
  static constexpr size_t kParallelThreshold = 8192;
  static constexpr size_t kBlockSize = 512;
  // colored-gs lays large sheets out in bands of about this many particles (SweepRanges),
  // given at least kMinBands of them; `banding = false` keeps the flat layout (benchmarks).
  static constexpr size_t kBandParticles = 4096;
  static constexpr int kMinBands = 4;
  // Edges shorter than this fraction of their sheet's mean length form the stretch sweep's late
  // set (bake): slivers (the stress suite's 0.1 mm beside 2 cm is 0.008), not merely stretched
  // cells (a regular grid's short sides reach it at an aspect ratio of about 15).
  static constexpr float kLateEdgeFraction = 0.1f;
  // The strain cap's passes a substep at most (SolverSettings::strainCap): the stress suite's
  // swing at the defaults still peaked at 1.26 after 32. They stop sooner once they have
  // visited kStrainCapEdgeVisits edges and self-contacts, and a world of more than kStrainCapEdges edges gets
  // none: a large sheet strained all over (256 x 256 hung at 1 x 5 in its first second) gains
  // nothing from them (its peak strain rose from 0.74 to 0.83, and to 0.84 with 8 times the
  // visits), and 64 full passes tripled its step.
  static constexpr size_t kStrainCapPasses = 64;
  static constexpr size_t kStrainCapEdgeVisits = size_t(1) << 18;
  static constexpr size_t kStrainCapEdges = size_t(1) << 17;
  bool banding = true;
  // false: every pass of the strain cap visits every edge and runs the box pass over every
  // particle (the self-contacts are the same either way; tests compare the two).
  bool strainCapActiveSet = true;
  // The structure hash (world_io.cpp) just before the world's first split; 0 before one.
  uint64_t preSplitStructure = 0;
  // Refinement's sizing pass, kept between steps so a step allocates nothing: each triangle's
  // current normal (not normalised: twice its area) and that normal's length.
  std::vector<Vec3f> refineNormals;
  std::vector<float> refineNormalLengths;
};

// World's private implementation is the engine's state.
struct World::Impl : WorldState {};
struct WorldAccess {
  static WorldState& state(World& w) { return *w.state_; }
  static const WorldState& state(const World& w) { return *w.state_; }
};
inline WorldState& stateOf(World& w) { return WorldAccess::state(w); }
inline const WorldState& stateOf(const World& w) { return WorldAccess::state(w); }

// Rebuilds what needsBake names (the layout, then the pins' part); step() runs it when it is
// set. Deterministic.
void bake(WorldState& w);

// The sheet an id names, or null.
inline const SheetRecord* findSheet(const WorldState& w, SheetId id) {
  const uint32_t d = w.sheetIds.find(id.index, id.generation);
  return d == IdSlots::kFree ? nullptr : &w.sheets[d];
}

// Everything a step changes that outlives it, in one list: what a snapshot holds (with the
// time beside it). The arrays whose size the structure fixes (f(array)), and those whose size
// is stored with them (g(array)).
template <class W, class Fixed, class Sized>
void forEachDynamicArray(W& w, Fixed&& f, Sized&& g) {
  const auto state = [&](Field kind, auto& field) {
    if (kind == Field::kState) f(field);
  };
  ParticleStore::forEachField(state, w.particles);
  StencilStore::forEachField(state, w.stencils);
  f(w.sleep);
  f(w.boxes);
  for (auto& r : w.boxRecords) g(r.keys);
  f(w.colliders);
  for (auto& r : w.colliderRecords) g(r.keys);
  for (auto& h : w.handles) f(h.anchor), f(h.releasedInverseMass), f(std::span(&h.driving, 1)), g(h.keys);
}

}  // namespace crease
