// Sleeping (SheetDesc::sleep): a sheet still for long enough stops exactly where it is; while
// every sheet sleeps a substep only moves the bodies. Sheets meet one another only through
// bodies, so a sleeping sheet beside an awake one is skipped by predict, the colour sweeps and
// the velocity update (forAwake), and held: whatever the other stages (tethers, the global
// step, Jacobi, serial-gs, the strain cap) did to it is undone.
#include "engine/src/world_internal.hpp"

namespace crease {

void wakeSheet(WorldState& w, uint32_t k) { w.sleep[k] = {}; }

void wakeAll(WorldState& w) {
  for (SheetSleep& s : w.sleep) s = {};
}

bool allAsleep(const WorldState& w) {
  return !w.sleep.empty() && std::all_of(w.sleep.begin(), w.sleep.end(), [](const SheetSleep& s) { return s.asleep; });
}

static bool overlaps(const SheetSleep& s, const Vec3f& lo, const Vec3f& hi) {
  return !((lo.array() > s.hi.array()).any() || (hi.array() < s.lo.array()).any());
}

void wakeNearMotion(WorldState& w, double tEnd) {
  if (!std::any_of(w.sleep.begin(), w.sleep.end(), [](const SheetSleep& s) { return s.asleep; })) return;
  const auto wakeOverlapping = [&](const Vec3f& lo, const Vec3f& hi) {
    for (SheetSleep& s : w.sleep)
      if (s.asleep && overlaps(s, lo, hi)) s = {};
  };
  for (const BoxState& b : w.boxes)  // swept over the substep
    if (b.displacement != Vec3f::Zero()) wakeOverlapping(b.min.cwiseMin(b.min - b.displacement), b.max.cwiseMax(b.max - b.displacement));
  for (size_t c = 0; c < w.colliders.size(); ++c) {
    const ColliderState& s = w.colliders[c];
    if (s.displacement == Vec3f::Zero()) continue;
    const ColliderGeometry& g = w.colliderRecords[c].geometry;
    const Vec3f from = s.translation - s.displacement;
    wakeOverlapping((g.lo + s.translation).cwiseMin(g.lo + from), (g.hi + s.translation).cwiseMax(g.hi + from));
  }
  for (const HandleState& handle : w.handles) {
    // driveHandles lets go once a substep's end passes the release: this one (w.time is still
    // its start), if the last did not.
    bool moved = !handle.driving && tEnd > handle.release && w.time <= handle.release;
    for (uint32_t i : handle.particles) moved = moved || w.particles.p(i) != w.particles.position[i];
    if (moved)
      if (const uint32_t sheet = sheetOfParticle(w, handle.particles[0]); w.sleep[sheet].asleep) wakeSheet(w, sheet);
  }
}

void holdSleepers(WorldState& w) {
  ParticleStore& ps = w.particles;
  for (size_t k = 0; k < w.sheets.size(); ++k)
    if (w.sleep[k].asleep)
      for (uint32_t i = w.sheets[k].particleBegin; i < w.sheets[k].particleBegin + w.sheets[k].particleCount; ++i)
        ps.p(i) = ps.position[i];
}

void updateSleep(WorldState& w, float dt) {
  ParticleStore& ps = w.particles;
  for (size_t k = 0; k < w.sheets.size(); ++k) {
    const SheetRecord& sheet = w.sheets[k];
    SheetSleep& s = w.sleep[k];
    if (!sheet.sleeps || s.asleep) continue;
    const uint32_t begin = sheet.particleBegin, end = begin + sheet.particleCount;
    const float limit2 = WorldState::kSleepSpeed * WorldState::kSleepSpeed;
    bool still = true;
    for (uint32_t i = begin; i < end && still; ++i) still = ps.velocity[i].squaredNorm() < limit2;
    s.stillFor = still ? s.stillFor + dt : 0.0f;
    if (s.stillFor < WorldState::kSleepSeconds) continue;
    // Asleep: at rest where it is. Its bounds, grown by how far a body reaches for it.
    const float reach = sheet.material.collisionThickness + 0.5f * sheet.material.thickness;
    s.asleep = 1;
    s.lo = Vec3f::Constant(INFINITY), s.hi = Vec3f::Constant(-INFINITY);
    for (uint32_t i = begin; i < end; ++i) {
      ps.velocity[i].setZero();
      ps.p(i) = ps.position[i];
      s.lo = s.lo.cwiseMin(ps.position[i]), s.hi = s.hi.cwiseMax(ps.position[i]);
    }
    s.lo.array() -= reach, s.hi.array() += reach;
  }
}

}  // namespace crease
