// One substep of DESIGN 1.1: kinematics, predict, collide, the solve's iterations, the strain
// cap, the velocity update, plasticity and damage.
#include <algorithm>
#include <chrono>

#include "engine/src/world_internal.hpp"
#include "systems/bending_system.hpp"
#include "systems/box_collision_system.hpp"
#include "systems/collider_system.hpp"
#include "systems/jacobi_system.hpp"
#include "systems/kinematics_system.hpp"
#include "systems/predict_system.hpp"
#include "systems/stretch_system.hpp"
#include "systems/tether_system.hpp"
#include "systems/update_system.hpp"

namespace crease {

// Runs solve(begin, end, independent) over every range of a sweep in order. A colour's
// constraints share no written particle (independent = true: they may be solved in any
// order, eight at a time, or across the arena's threads when the colour is large enough);
// the overflow set is solved in order on the calling thread. Colours are split statically,
// so a thread meets the same region of the sheet in every colour and keeps it in its cache.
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

// Milliseconds since `since`, restarting it: the stages of a substep in turn.
static double lap(std::chrono::steady_clock::time_point& since) {
  const auto now = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - since).count();
  since = now;
  return ms;
}

// 1. Kinematics: keyframed boxes, colliders and handles move to their place at the substep's end.
static void moveKinematics(WorldState& w, double tEnd) {
  for (size_t b = 0; b < w.boxes.size(); ++b) {
    const Vec3f offset = evaluateKeys(w.boxRecords[b].keys, tEnd);
    const Vec3f newMin = w.boxRecords[b].restMin + offset;
    w.boxes[b].displacement = newMin - w.boxes[b].min;
    w.boxes[b].min = newMin;
    w.boxes[b].max = w.boxRecords[b].restMax + offset;
  }
  for (size_t c = 0; c < w.colliders.size(); ++c) {
    const Vec3f translation = evaluateKeys(w.colliderRecords[c].keys, tEnd);
    w.colliders[c].displacement = translation - w.colliders[c].translation;
    w.colliders[c].translation = translation;
  }
  if (!w.handles.empty()) driveHandles(w.particles, w.handles, tEnd);
  wakeNearMotion(w, tEnd);
}

// 3. Collide: box and collider contacts of the predicted positions (swept, relative to each
// body), then each self-colliding sheet's vertex-triangle (and edge-edge) pairs.
static void collideWithBodies(WorldState& w) {
  w.contacts.clear();
  if (!w.boxes.empty() || !w.colliders.empty())
    for (size_t k = 0; k < w.sheets.size(); ++k) {
      const SheetRecord& s = w.sheets[k];
      if (!(s.systems & kSystemBoxCollision) || w.sleep[k].asleep) continue;
      const size_t begin = s.particleBegin, end = s.particleBegin + s.particleCount;
      const float margin = s.material.collisionThickness, radius = 0.5f * s.material.thickness;
      findBoxContacts(w.particles, begin, end, w.boxes, margin, radius, s.material.friction, w.contacts);
      for (uint32_t c = 0; c < w.colliders.size(); ++c)
        findColliderContacts(w.particles, begin, end, w.colliderRecords[c].geometry, w.colliders[c],
                             uint32_t(w.boxes.size()) + c, margin, radius, s.meanEdgeLength,
                             std::max(w.colliders[c].friction, s.material.friction), w.contacts);
      ++w.profile.boxCollisionPasses;
    }
  w.profile.boxContacts = w.contacts.size();
}

// What the colliders' contacts gave the sheets this substep (World::colliderContact): a
// particle's correction x over the substep h is the impulse m x / h.
static void addColliderImpulses(WorldState& w, float h) {
  for (ColliderTouch& t : w.colliderTouch) t.particles = 0;
  for (const Contact& c : w.contacts) {
    if (c.body < w.boxes.size() || !(c.normalShift > 0)) continue;
    ColliderTouch& t = w.colliderTouch[c.body - w.boxes.size()];
    ++t.particles;
    const Vec3f shift = c.normalShift * c.normal + c.frictionShift;
    t.impulse += shift.cast<double>() / (double(w.particles.inverseMass(c.particle)) * double(h));
  }
}

static void collideWithSelf(WorldState& w, float h) {
  w.selfContacts.clear();
  for (size_t k = 0; k < w.sheets.size(); ++k)
    if (const SheetRecord& s = w.sheets[k]; (s.systems & kSystemSelfCollision) && !w.sleep[k].asleep) {
      findSelfContacts(w.particles, s.selfCollision, s.material.collisionThickness, s.material.friction, h,
                       s.systems & kSystemSelfCollisionEdges, w.selfContacts);
      ++w.profile.selfCollisionPasses;
    }
  w.profile.selfContacts = w.selfContacts.size();
}

// One Jacobi iteration: every constraint reads the sweep's old positions.
static void iterateJacobi(WorldState& w, float invH2) {
  ParticleStore& ps = w.particles;
  Vec3f* delta = w.jacobiDelta.data();
  const float omega = w.solver.relaxation;
  forRange(w, w.edges.size(), [&](size_t b, size_t e) { jacobiStretchCorrections(w.edges, ps, b, e, invH2, delta); });
  forRange(w, ps.size(), [&](size_t b, size_t e) { jacobiApply(ps, w.stretchAdjacency, delta, b, e, omega); });
  forRange(w, sweptEnd(w.bendSweep), [&](size_t b, size_t e) { jacobiBendCorrections(w.stencils, ps, b, e, invH2, delta); });
  forRange(w, ps.size(), [&](size_t b, size_t e) { jacobiApply(ps, w.bendAdjacency, delta, b, e, omega); });
}

// One Gauss-Seidel iteration: the stretch colours, the bending colours, then the slivers'
// edges (the bake's late set), last to move. serial-gs: every edge, then every stencil, in
// mesh order, one at a time.
static void iterateGaussSeidel(WorldState& w, float complianceScale) {
  ParticleStore& ps = w.particles;
  if (w.solver.method == SolverMethod::kSerialGaussSeidel) {
    for (const uint32_t e : w.meshOrderEdges) solveStretch(w.edges, ps, e, e + 1, complianceScale);
    const bool rest = w.stencils.hasRestState();
    for (const uint32_t s : w.meshOrderStencils)
      rest ? solveBendingWithRest(w.stencils, ps, s, s + 1, complianceScale)
           : solveBending(w.stencils, ps, s, s + 1, complianceScale);
    return;
  }
  const auto edgeParticle = [&](size_t e) { return w.edges.particles[e][0]; };
  const auto stencilParticle = [&](size_t s) { return w.stencils.particles[s][0]; };
  sweep(w, w.stretchSweep, [&](size_t begin, size_t end, bool independent) {
    forAwake(w, begin, end, edgeParticle, [&](size_t b, size_t e) {
      if (independent && w.useAvx2)
        solveStretchAvx2(w.edges, ps, b, e, complianceScale);
      else
        solveStretch(w.edges, ps, b, e, complianceScale);
    });
  });
  sweep(w, w.bendSweep, [&](size_t begin, size_t end, bool independent) {
    forAwake(w, begin, end, stencilParticle, [&](size_t b, size_t e) {
      if (w.stencils.hasRestState())
        solveBendingWithRest(w.stencils, ps, b, e, complianceScale);
      else if (independent && w.useAvx2)
        solveBendingAvx2(w.stencils, ps, b, e, complianceScale);
      else
        solveBending(w.stencils, ps, b, e, complianceScale);
    });
  });
  if (const SweepRanges& r = w.stretchSweep; r.hasLate)
    forAwake(w, r.start[r.lateRange()], r.start[r.lateRange() + 1], edgeParticle,
             [&](size_t b, size_t e) { solveStretch(w.edges, ps, b, e, complianceScale); });
}

// 4. The solve's iterations; multipliers start at zero every substep. Each iteration: the
// global step's blocks, tethers, the sweeps, then self-contacts and box contacts.
static void solveConstraints(WorldState& w, float h) {
  ParticleStore& ps = w.particles;
  const float invH2 = 1.0f / (h * h);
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
    if (w.solver.method == SolverMethod::kJacobi)
      iterateJacobi(w, invH2);
    else
      iterateGaussSeidel(w, complianceScale);
    if (!w.selfContacts.empty()) solveSelfContacts(ps, w.selfContacts);
    if (!w.contacts.empty()) solveContacts(ps, w.contacts);
  }
}

// 6. Plasticity, then damage; whether they ran. (A plastic sheet with bending off has no
// stencils, and then no rest state.)
static bool applyPlasticityAndDamage(WorldState& w) {
  if (!(w.anyPlasticity || w.anyDamage) || !w.stencils.hasRestState()) return false;
  for (size_t k = 0; k < w.sheets.size(); ++k) w.plasticMaterials[k].held = w.sleep[k].asleep != 0;
  if (w.anyPlasticity) {
    forRange(w, w.stencils.size(),
             [&](size_t b, size_t e) { applyPlasticity(w.stencils, w.particles, w.plasticMaterials, b, e); });
    const auto& increment = w.stencils.plasticIncrement;
    w.profile.plasticEvents += std::count_if(increment.begin(), increment.end(), [](float d) { return d > 0; });
  }
  if (w.anyDamage)
    forRange(w, w.stencils.size(), [&](size_t b, size_t e) { applyDamage(w.stencils, w.plasticMaterials, b, e); });
  ++w.profile.plasticityPasses;
  return true;
}

// One substep of DESIGN 1.1, its stages in order. A skipped stage's time goes to the next.
void substep(WorldState& w, float h) {
  const double tEnd = w.time + h;
  ParticleStore& ps = w.particles;
  StepProfile& prof = w.profile;
  auto clock = std::chrono::steady_clock::now();

  moveKinematics(w, tEnd);
  prof.kinematicsMs += lap(clock);
  if (allAsleep(w)) {  // nothing to solve: the bodies have moved, and no sheet is near them
    w.time = tEnd;
    return;
  }
  const bool sleepers = std::any_of(w.sleep.begin(), w.sleep.end(), [](const SheetSleep& s) { return s.asleep; });

  const auto self = [](size_t i) { return uint32_t(i); };
  forRange(w, ps.size(), [&](size_t begin, size_t end) {
    forAwake(w, begin, end, self, [&](size_t b, size_t e) { predictParticles(ps, b, e, w.gravity, h); });
  });
  prof.predictMs += lap(clock);

  collideWithBodies(w);
  if (prof.boxCollisionPasses > 0) prof.boxCollisionMs += lap(clock);
  collideWithSelf(w, h);
  if (prof.selfCollisionPasses > 0) prof.selfCollisionMs += lap(clock);

  solveConstraints(w, h);
  if (!w.colliders.empty()) addColliderImpulses(w, h);
  // Contacts come from the predicted positions, so the solve can still drag a particle that
  // had none into a box: the last box pass pushes it out, after the strain cap's passes
  // (each of which ends with it).
  const bool capped = w.solver.strainCap > 0 && w.edges.size() <= WorldState::kStrainCapEdges && capStrain(w);
  if (!capped) lastBoxPass(w);
  if (sleepers) holdSleepers(w);
  prof.solveMs += lap(clock);

  forRange(w, ps.size(), [&](size_t begin, size_t end) {
    forAwake(w, begin, end, self, [&](size_t b, size_t e) { updateParticles(ps, b, e, h, w.solver.damping); });
  });
  prof.updateMs += lap(clock);

  if (applyPlasticityAndDamage(w)) prof.plasticityMs += lap(clock);
  w.time = tEnd;
}

}  // namespace crease
