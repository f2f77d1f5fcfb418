#pragma once
// The Crease world: sheets of paper, boxes and colliders that press them, handles that pull them.
// Units are SI: m, kg, s, N.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "crease/parallel.hpp"
#include "crease/types.hpp"

namespace crease {

// Systems a sheet switches on (DESIGN 2: what is off costs nothing).
enum SystemFlags : uint32_t {
  kSystemStretch = 1u << 0,
  kSystemBend = 1u << 1,
  kSystemBoxCollision = 1u << 2,
  kSystemPlasticity = 1u << 3,  // curvature yield moves bending strain into a stored rest angle
  kSystemDamage = 1u << 4,      // plastic events weaken the hinge: B_eff = B / (1 + gamma delta)
  kSystemSelfCollision = 1u << 5,  // layers of the sheet keep the collision thickness apart
  // With self-collision: edge-edge pairs too, not only vertex-triangle ones (docs/solver.md, "Collision")
  kSystemSelfCollisionEdges = 1u << 6,
};

enum class SolverMethod {
  kColoredGaussSeidel,  // colour by colour, each colour in parallel (default)
  kSerialGaussSeidel,   // mesh order, one thread
  kJacobi,              // every constraint reads the sweep's old positions; averaged, relaxed corrections
  kPbd,                 // plain PBD (Mueller et al. 2007): colored-gs sweeps that project every constraint
                        // fully (stiffness 1, no compliance): stiffness then depends on iterations and dt
};

// The global step (DESIGN 1.3.1): prefactored tension and bending blocks at the start of every
// iteration, for the sheets whose stretch the solve holds rigid (SheetRecord::stretchRigid);
// compliant sheets are swept as with kOff. Not with plain PBD, which has no compliance to honour.
enum class GlobalSolve {
  kOff,     // the coloured sweeps alone
  kDirect,  // sparse Cholesky factors (Eigen's SimplicialLDLT), refactored when pins, damage or h change
};

struct Material {
  float density = 0.080f;            // areal density, kg/m^2, > 0
  float bendingStiffness = 3e-4f;    // B, N m, >= 0
  float stretchCompliance = 0.0f;    // per unit of sheet, m/N, >= 0 (0 = inextensible)
  float yieldCurvature = 10.0f;      // kappa, 1/m, > 0 (used by plasticity)
  float weakening = 0.8f;            // gamma, dimensionless, >= 0 (used by damage)
  float friction = 0.3f;             // Coulomb coefficient against boxes and between its own layers, >= 0
  float thickness = 1e-4f;           // m, > 0
  float collisionThickness = 0.0f;   // m, >= 0; 0 = a quarter of the mean edge length
};

struct SolverSettings {
  int substeps = 1;                  // >= 1
  int iterations = 2;                // >= 1; on the accuracy chart's front (docs/accuracy.md)
  SolverMethod method = SolverMethod::kColoredGaussSeidel;
  float damping = 0.0f;              // velocity damping rate, 1/s, >= 0
  float relaxation = 1.5f;           // Jacobi's relaxation factor omega, in (0, 2)
  bool vectorize = true;             // AVX2 sweeps where the CPU has them (bit-identical to scalar)
  // Strain cap (docs/solver.md, after Provot 1995): after each substep's iterations, a rigid
  // edge with a free end longer than (1 + strainCap) or shorter than (1 - strainCap) times its
  // rest length is projected to that bound, then the self-contacts and boxes at the particles
  // moved, pass after pass, until none is outside (or the passes' budget runs out). It holds
  // the edges an impact stretches at few iterations. A substep without such an edge pays one
  // read of the edges and is otherwise unchanged, to the bit.
  float strainCap = 0.3f;            // in [0, 1); 0 skips it
  // Chebyshev acceleration (docs/solver.md, after Wang 2015): from the 4th iteration of a
  // substep to the one before its last, each iterate (positions and XPBD multipliers) is
  // pushed on past the one two before it, x = omega_k (x_hat - x_{k-2}) + x_{k-2}. rho
  // estimates the iteration's spectral radius: too high and it overshoots.
  float chebyshevRho = 0.7f;         // in [0, 1); 0 skips it (as do 4 iterations or fewer)
  GlobalSolve global = GlobalSolve::kOff;
  // The tension block's edge stiffness as beta = h^2 k_s / m, m the sheet's mean free particle
  // mass (dimensionless): higher holds the edges closer, at a worse conditioned matrix.
  float globalStiffness = 1e5f;      // beta, finite, > 0

  bool operator==(const SolverSettings&) const = default;
};

struct RefineDesc {
  bool enabled = false;
  uint32_t maxParticles = 0;       // the most the sheet may grow to (>= its own count); 0: four times it
  float minEdge = 0;               // m, no edge is split into halves shorter; 0: a quarter of the mean rest edge
  uint32_t maxSplitsPerStep = 32;  // > 0
};

struct SheetDesc {
  std::vector<Vec3> positions;                     // rest positions, m
  std::vector<std::array<uint32_t, 3>> triangles;  // consistently oriented
  Material material;
  uint32_t systems = kSystemStretch | kSystemBend;
  // Empty, or one factor per particle (finite, > 0): its lumped mass (density times a third
  // of its triangles' area) times the factor.
  std::vector<float> massScale;
  // Sleeping: once every particle has moved slower than 1 mm/s for 1 s, the sheet stops
  // exactly where it is and its steps cost a check, until a box, collider or handle near it
  // moves, the host changes it (pins, handles, targets, solver, gravity) or World::wake.
  bool sleep = true;
  // Refinement while the sheet runs (World::topologyVersion): edges are split at their rest
  // midpoints where the sheet bends sharply across them, so a crease can form along any line,
  // not only along the mesh's edges.
  RefineDesc refine;
};

struct Keyframe {
  float time = 0;  // s
  Vec3 offset;     // m, from where the box, collider or handle's particles were when added (HandleDesc)
};

struct BoxDesc {
  Vec3 min, max;       // m, axis-aligned, min <= max on every axis
  float friction = 0.5f;  // Coulomb coefficient, >= 0 (the contact uses the larger of box and sheet)
  std::vector<Keyframe> keys;  // empty = static
};

enum class ColliderShape { kSphere, kCapsule, kPlane, kMesh };

// A collider a sheet with kSystemBoxCollision meets as it meets boxes: a sphere (center,
// radius), a capsule (the segment a-b, radius), a half-space (solid below the plane through
// point with the outward normal) or a one-sided triangle mesh (outside where its
// counter-clockwise triangles face; open meshes allowed). Moved only by translations.
struct ColliderDesc {
  ColliderShape shape = ColliderShape::kSphere;
  Vec3 center;                                     // sphere, m
  float radius = 0;                                // sphere and capsule, m, > 0
  Vec3 a, b;                                       // capsule, m
  Vec3 point, normal;                              // plane, m; normal non-zero (it is normalized)
  std::vector<Vec3> vertices;                      // mesh, m
  std::vector<std::array<uint32_t, 3>> triangles;  // mesh, each of positive area
  float friction = 0.5f;        // Coulomb coefficient, >= 0 (the contact uses the larger of collider and sheet)
  std::vector<Keyframe> keys;   // translations from where it was added; empty = static
};

// What a collider did in the last step (a sleeping sheet pushes on nothing: it counts none).
struct ColliderContact {
  size_t particles = 0;  // particles it pushed in the step's last substep
  Vec3 impulse;          // N s, summed over the step: what it gave the sheets (resting on top: y > 0)
};

struct HandleDesc {
  SheetId sheet;
  std::vector<uint32_t> particles;  // sheet-local particle indices
  // Offsets from where the particles are when the handle is added (a grab holds the paper
  // where it lies), or from their rest positions; the two agree before the first step.
  bool offsetsFromRest = false;
  std::vector<Keyframe> keys;       // empty: held where they are
  float release = std::numeric_limits<float>::infinity();  // s: stops driving then
};

// What the world holds, and the layout of its last bake (World::bake, or the first step after
// a change): colours and sets are 0 before the first.
struct WorldInfo {
  size_t particles = 0, edges = 0, stencils = 0;
  int stretchColours = 0, bendColours = 0;  // the layout's (serial-gs and jacobi keep it, sweeping otherwise)
  int stretchColourBound = 0, bendColourBound = 0;  // lower bounds (most constraints on one particle)
  size_t stretchOverflow = 0, bendOverflow = 0;       // constraints in the serial overflow set
  size_t stretchLate = 0;  // slivers' edges, solved in order after the bending sweep
  // Constraints per colour, then the overflow set, then the late set (each if any).
  std::vector<uint32_t> stretchColourSizes, bendColourSizes;
  int threads = 1;
  GlobalSolve globalSolve = GlobalSolve::kOff;  // what runs: kOff when no sheet is covered
  int64_t globalFactorizations = 0;             // numeric factorizations so far, both blocks counted
};

// Diagnostics of the current state (DESIGN 3.2); evaluated on demand, never inside step().
struct SheetMeasures {
  double maxEdgeStrain = 0;    // max |L'/L - 1|
  // The edge that has it (its particles, in the caller's order; {0, 0} if no edge is strained)
  // and its L'/L - 1 (signed: under 0 is compressed).
  std::array<uint32_t, 2> mostStrainedEdge{};
  double mostStrainedEdgeStrain = 0;
  double rmsEdgeStrain = 0;    // root mean square of L'/L - 1: the stretch constraints' residual
  double bendingEnergy = 0;    // J
  double kineticEnergy = 0;    // J
  double potentialEnergy = 0;  // J, gravitational: -m g . x (zero at the origin)
  // J: kinetic + potential + bending + the stretch energy of compliant edges (none under
  // kPbd, which holds them rigid); particles without mass (pinned, driven) carry none.
  double totalEnergy = 0;
  double penetration = 0;      // m, the deepest any free particle is inside a box or collider (pins may be)
  double maxDrop = 0;          // m, largest downward displacement from the rest position (>= 0)
  double maxSpeed = 0;         // m/s
  Vec3 momentum;               // of the free particles, kg m/s
  Vec3 angularMomentum;        // about the sheet's centre of mass (free particles), kg m^2/s
  double maxPlasticCurvature = 0;  // max |k_p - k_rest|, 1/m
  double maxDamage = 0;            // max delta
  int64_t plasticStencils = 0;     // stencils that have yielded
  int64_t refinements = 0;         // edges split since the sheet was added (SheetDesc::refine)
  bool finite = true;
  bool asleep = false;         // SheetDesc::sleep
};

// Where the last step() spent its time (ms, summed over substeps) and how often each
// optional system ran: a system a scene does not switch on shows zero passes.
struct StepProfile {
  double kinematicsMs = 0, predictMs = 0, boxCollisionMs = 0, selfCollisionMs = 0, solveMs = 0, updateMs = 0,
         plasticityMs = 0;
  int64_t boxCollisionPasses = 0, selfCollisionPasses = 0, plasticityPasses = 0;
  int64_t strainCapPasses = 0;  // passes of the strain cap that found an edge outside it, summed over substeps
  size_t boxContacts = 0, selfContacts = 0;  // found in the last substep
  int substeps = 0;                          // taken by the step
  int64_t plasticEvents = 0;                 // yield events: stencils whose plastic curvature moved, summed over substeps
};

// Whether the simulation is still sound. A step that leaves a non-finite value sets
// nonFinite; from then on step() refuses to advance (it returns kNonFinite again and counts
// the refusal) until restore() brings back a finite state.
struct WorldHealth {
  bool nonFinite = false;
  double time = 0;                     // s, the world's time when it was found
  uint64_t nonFiniteParticles = 0;     // particles with a non-finite position at that time
  uint64_t refusedSteps = 0;           // step() calls refused since then
};

// Debug drawing (see World::debugDraw): lines and points in world space, colours as 0xRRGGBBAA.
enum DebugDrawFlags : uint32_t {
  kDrawConstraintColours = 1u << 0,  // every stretch constraint, in the colour of its sweep range
  kDrawDamage = 1u << 1,             // damaged hinges, yellow (little) to red (the most in the world)
  kDrawCreases = 1u << 2,            // hinges that have yielded, blue
  kDrawPins = 1u << 3,               // pinned and handle-driven particles
  kDrawBoxes = 1u << 4,              // the boxes' twelve edges
  kDrawColliders = 1u << 5,          // spheres and capsules as circles, planes as a cross, meshes' edges
  kDrawAll = 0x3fu,
};

struct DebugDraw {
  void (*line)(void* context, Vec3 a, Vec3 b, uint32_t rgba) = nullptr;
  void (*point)(void* context, Vec3 p, uint32_t rgba) = nullptr;
  void* context = nullptr;
  uint32_t flags = kDrawAll;
};

// A world's settings, each with its default: World::create checks them all.
struct WorldDesc {
  Vec3 gravity{0.0f, -9.81f, 0.0f};  // m/s^2
  SolverSettings solver;
  int threads = 1;                    // see setThreads
  size_t maxParticles = 4'000'000;
};

// A World is used from one thread at a time (its own parallelism is inside step()); snapshot,
// snapshotSize and debugDraw may still finish a pending bake, so they are not safe to call
// concurrently.

class World {
 public:
  World();  // the defaults of WorldDesc
  ~World();
  // A world from a description; on a bad setting, *out stays empty and the status names it.
  static Status create(const WorldDesc& desc, std::unique_ptr<World>* out);
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  // Moves the whole world; the moved-from World may only be assigned to or destroyed.
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;

  Status setGravity(Vec3 g);                    // m/s^2, finite
  Status setSolver(const SolverSettings& s);
  // Threads: the world sizes its own tbb::task_arena (threads = 1 runs on the calling thread
  // alone), borrows the host's (crease/tbb_arena.hpp), or calls the host's job system through
  // a ParallelFor with `workers` threads. Every choice gives the same bits.
  Status setThreads(int threads);               // >= 1, or 0 for all hardware threads
  Status setParallelFor(const ParallelFor& parallelFor, int workers);
  Status setMaxParticles(size_t limit);         // refuse sheets that would exceed it

  Status addSheet(const SheetDesc& desc, SheetId* id);
  Status removeSheet(SheetId sheet);            // its handles go with it
  Status wake(SheetId sheet);                   // a sleeping sheet moves again (SheetDesc::sleep)
  Status pin(SheetId sheet, std::span<const uint32_t> particles);
  Status unpin(SheetId sheet, std::span<const uint32_t> particles);  // back to their own mass
  Status addBox(const BoxDesc& desc, BoxId* id);
  Status removeBox(BoxId box);
  // Targets: boxes, colliders and handles alike move to where they were added plus `offset`
  // (m), reached `seconds` from now, linearly; each replaces the keyframes. (0 jumps there in
  // the next substep: give fast bodies a time to travel.)
  Status setBoxTarget(BoxId box, Vec3 offset, float seconds);
  Status addCollider(const ColliderDesc& desc, ColliderId* id);
  Status removeCollider(ColliderId collider);
  Status setColliderTarget(ColliderId collider, Vec3 offset, float seconds);
  Status colliderContact(ColliderId collider, ColliderContact* out) const;
  Status addHandle(const HandleDesc& desc, HandleId* id);
  Status removeHandle(HandleId handle);         // its particles get their mass back
  Status setHandleTarget(HandleId handle, Vec3 offset, float seconds);

  // Does now the set-up the next step would do first after a new sheet, a pin or a new method
  // (colouring, tethers), so a host pays for it at load time rather than in a frame.
  Status bake();
  // Advances by dt seconds (substeps of dt / substeps). Returns kNonFinite (naming the
  // particle) if the state stopped being finite, and refuses to step again (see WorldHealth).
  Status step(float dt);
  WorldHealth health() const;

  double time() const;
  StepProfile lastStepProfile() const;
  WorldInfo info() const;
  size_t particleCount(SheetId sheet) const;
  // Copies a sheet's current positions (m) in the order they were given.
  Status copyPositions(SheetId sheet, std::span<Vec3> out) const;
  Status copyRestPositions(SheetId sheet, std::span<Vec3> out) const;
  Status copyTriangles(SheetId sheet, std::span<std::array<uint32_t, 3>> out) const;
  size_t triangleCount(SheetId sheet) const;
  // Counts the changes of a sheet's topology (refinement): 0 as added, one more after each
  // step that split its edges; UINT64_MAX for a stale id. New particles come after the old
  // ones, whose order never changes; copyTriangles gives the new triangles.
  uint64_t topologyVersion(SheetId sheet) const;
  // Interleaved vertex buffer: vertex k's position at out[k * stride + positionOffset] and its
  // unit normal (area-weighted over its triangles) at out[k * stride + normalOffset], 3 floats
  // each, in the caller's vertex order.
  Status copyVertices(SheetId sheet, std::span<float> out, size_t stride, size_t positionOffset,
                      size_t normalOffset) const;

  // Save and restore: the dynamic state (positions, velocities, masses, plastic state, boxes,
  // handles, time) behind a versioned, checksummed header. A world restores a snapshot of
  // itself or of a world built the same way, and continues bit-identically; a truncated,
  // corrupted or foreign buffer is refused and the world is left as it was.
  size_t snapshotSize() const;
  Status snapshot(std::span<std::byte> out) const;
  Status restore(std::span<const std::byte> in);

  // Calls draw.line / draw.point for what draw.flags select (outside the step).
  void debugDraw(const DebugDraw& draw) const;

  // Whether an id names something in this world now.
  bool isValid(SheetId id) const;
  bool isValid(BoxId id) const;
  bool isValid(HandleId id) const;
  bool isValid(ColliderId id) const;

  // Queries on a stale id return what cannot be real: measure gives finite = false and NaNs,
  // foldAngleDeg and creaseOffset NaN, selfIntersections -1, particleCount and triangleCount 0.
  SheetMeasures measure(SheetId sheet) const;
  // Fold probe (DESIGN 3.3): angle in degrees between the area-weighted mean normals of the
  // triangles whose rest centroids lie on either side of the line (x0,z0)-(x1,z1).
  double foldAngleDeg(SheetId sheet, std::array<float, 4> lineXZ) const;
  // Where the sheet creased (metric crease_offset_m): the RMS distance in m of the yielded
  // hinges' rest midpoints from the infinite line through (x0,z0) and (x1,z1), each weighted
  // by its |plastic curvature| times its rest length; NaN without a yielded hinge.
  double creaseOffset(SheetId sheet, std::array<float, 4> lineXZ) const;
  // Pairs of non-adjacent triangles of the sheet that intersect (should stay 0; -1: no such sheet).
  int64_t selfIntersections(SheetId sheet) const;
  // FNV-1a over the bits of every position, all sheets in order: equal hashes, equal states.
  uint64_t stateHash() const;

 private:
  struct Impl;  // the engine's state, private to it
  friend struct WorldAccess;
  std::unique_ptr<Impl> state_;
};

}  // namespace crease
