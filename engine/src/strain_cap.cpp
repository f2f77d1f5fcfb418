// The strain cap (SolverSettings::strainCap, after Provot 1995) and the substep's last box pass.
#include <bit>

#include "engine/src/world_internal.hpp"
#include "systems/box_collision_system.hpp"
#include "systems/collider_system.hpp"
#include "systems/stretch_system.hpp"

namespace crease {

// The last box pass of a substep (see substep) over the particles forEachParticle names:
// it calls visit(i, sheet) for each, i free and sheet the index of its sheet. Contacts are
// found body by body (the same order as the collide stage's for one sheet) and solved without
// friction.
template <class ForEachParticle>
static void pushOutOfBodies(WorldState& w, ForEachParticle&& forEachParticle) {
  w.contacts.clear();
  for (uint32_t b = 0; b < w.boxes.size(); ++b)
    forEachParticle([&](uint32_t i, uint32_t sheet) {
      const float radius = 0.5f * w.sheets[sheet].material.thickness;
      findBoxContact(w.particles, i, w.boxes[b], b, w.boxes[b].min, w.boxes[b].max, radius, 0.0f, w.contacts);
    });
  for (uint32_t c = 0; c < w.colliders.size(); ++c)
    forEachParticle([&](uint32_t i, uint32_t sheet) {
      const SheetRecord& s = w.sheets[sheet];
      findColliderContact(w.particles, i, w.colliderRecords[c].geometry, w.colliders[c], uint32_t(w.boxes.size()) + c,
                          0.0f, 0.5f * s.material.thickness, s.meanEdgeLength, 0.0f, w.contacts);
    });
  solveContacts(w.particles, w.contacts);
}

void lastBoxPass(WorldState& w) {
  if (w.profile.boxCollisionPasses == 0) return;
  const ParticleStore& ps = w.particles;
  pushOutOfBodies(w, [&](auto&& visit) {
    for (uint32_t k = 0; k < w.sheets.size(); ++k)
      if (const SheetRecord& s = w.sheets[k]; s.systems & kSystemBoxCollision)
        for (uint32_t i = s.particleBegin; i < s.particleBegin + s.particleCount; ++i)
          if (ps.inverseMass(i) != 0.0f) visit(i, k);
  });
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
  cap.collidingSheet.assign(n, UINT32_MAX);
  for (uint32_t k = 0; k < w.sheets.size(); ++k)
    if (const SheetRecord& s = w.sheets[k]; s.systems & kSystemBoxCollision)
      std::fill_n(cap.collidingSheet.begin() + s.particleBegin, s.particleCount, k);
  cap.particleMark.assign(n, 0);
  cap.pass = 0;
}

// The strain cap's passes after a substep's iterations; returns whether any ran. Each pass ends
// with the self-contacts and the last box pass, or the cap would pull layers through each
// other and particles into boxes; the box pass has no friction, since a particle held against
// a face would keep the stretch it came with. The order alternates (forwards and back through
// the edge store) so a correction travels both ways. Where the contacts undo it the excess
// grows back, and the cap gives up once a pass ends with twice the one before. Serial, in a
// fixed order: the same bits at any thread count.
bool capStrain(WorldState& w) {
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
      lastBoxPass(w);
      for (const Contact& c : w.contacts) moved(c.particle);
    } else {  // the last box pass over the particles moved
      pushOutOfBodies(w, [&](auto&& visit) {
        for (uint32_t i : cap.moved)
          if (const uint32_t sheet = cap.collidingSheet[i]; sheet != UINT32_MAX) visit(i, sheet);
      });
    }
    ++w.profile.strainCapPasses;
    ran = true;
    if (!(excess < 2 * before)) break;
    before = excess;
  }
  return ran;
}

}  // namespace crease
