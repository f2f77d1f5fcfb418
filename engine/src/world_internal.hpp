#pragma once
// What the engine's units share: small helpers, the parallel loops, and the stages the step
// calls across files. Internal (engine/src only).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "engine/src/world_state.hpp"

namespace crease {

inline Status invalid(std::string m) { return Status::error(StatusCode::kInvalidArgument, std::move(m)); }
inline Status staleId(const char* what) { return Status::error(StatusCode::kStaleId, std::string("no such ") + what); }
inline bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline Vec3f toF(Vec3 v) { return {v.x, v.y, v.z}; }
inline Vec3 toV(const Vec3f& v) { return {v.x(), v.y(), v.z()}; }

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

// The index of the sheet that owns particle i.
inline uint32_t sheetOfParticle(const WorldState& w, uint32_t i) {
  for (uint32_t k = 0; k < w.sheets.size(); ++k)
    if (i >= w.sheets[k].particleBegin && i < w.sheets[k].particleBegin + w.sheets[k].particleCount) return k;
  return uint32_t(-1);
}

// The particles' own inverse masses, as addSheet gave them (sheets.cpp).
std::vector<float> restInverseMasses(const WorldState& w, const SheetRecord& s);

// Runs body(b, e) over blocks of [begin, end) on the world's threads: the host's job system
// when it gave one, else oneTBB with a static partition in the current arena. Inline when
// one thread or a small range (small sheets pay no threading).
template <class F>
void parallelBlocks(const WorldState& w, size_t begin, size_t end, size_t grain, F&& body) {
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
void forRange(const WorldState& w, size_t n, F&& body) {
  if (n < WorldState::kParallelThreshold) return body(size_t(0), n);
  parallelBlocks(w, 0, n, WorldState::kBlockSize, body);
}

// Sleeping (sleep.cpp). Wakes sheet k, or every sheet.
void wakeSheet(WorldState& w, uint32_t k);
void wakeAll(WorldState& w);
// Whether there are sheets and all of them sleep: a substep then only moves the bodies.
bool allAsleep(const WorldState& w);
// After the kinematics stage of the substep ending at tEnd (w.time its start): wakes the
// sleeping sheets a moving box or collider reaches, and those a handle moved or let go.
void wakeNearMotion(WorldState& w, double tEnd);
// Holds the sleeping sheets exactly still: their predicted positions back to their positions.
void holdSleepers(WorldState& w);
// Calls body(b, e) on the runs of [begin, end) that belong to awake sheets, where item i
// belongs to the sheet of particle particleOf(i) and items come sheet by sheet (particles
// do, and so does each range of the bake's layouts, which keep mesh order): a sleeping
// sheet's items are one run, found by bisection, so its step costs a search, not a sweep.
template <class ParticleOf, class F>
void forAwake(const WorldState& w, size_t begin, size_t end, ParticleOf&& particleOf, F&& body) {
  for (size_t k = 0; k < w.sheets.size() && begin < end; ++k) {
    if (!w.sleep[k].asleep) continue;
    const uint32_t lo = w.sheets[k].particleBegin, hi = lo + w.sheets[k].particleCount;
    const auto firstAtOrPast = [&](size_t from, uint32_t particle) {
      // Bisection by hand: clang 14's concepts reject libstdc++ 12's iota_view.
      size_t below = from, atOrPast = end;
      while (below < atOrPast) {
        const size_t mid = below + (atOrPast - below) / 2;
        if (particleOf(mid) < particle) below = mid + 1;
        else atOrPast = mid;
      }
      return below;
    };
    const size_t first = firstAtOrPast(begin, lo), last = firstAtOrPast(first, hi);
    if (first > begin) body(begin, first);
    begin = last;
  }
  if (begin < end) body(begin, end);
}
// After a step of dt: a sheet that has been still for long enough falls asleep.
void updateSleep(WorldState& w, float dt);

// Refinement (refine.cpp). The triangles' neighbours and flat cosines of a sheet that
// refines (SheetRecord); after a step, splits what the refining sheets ask for.
inline constexpr uint32_t kNoTriangle = UINT32_MAX;
void initRefinement(const WorldState& w, SheetRecord& sheet);
// What a snapshot must match: the arrays' sizes and the constraint order (world_io.cpp).
uint64_t structureHash(const WorldState& w);
void refineSheets(WorldState& w);
// Splits the given edges of sheet k (slot pairs) as a refinement pass that chose them would
// (tests, benchmarks); an edge that shares a triangle with one before it is left whole.
void splitEdges(WorldState& w, uint32_t k, std::span<const std::array<uint32_t, 2>> edges);

// One substep of DESIGN 1.1 (substep.cpp).
void substep(WorldState& w, float h);
// The strain cap's passes after a substep's iterations; returns whether any ran, each ending
// with the last box pass (strain_cap.cpp).
bool capStrain(WorldState& w);
// The last box pass of a substep: pushes out, without friction, any particle the solve dragged
// into a box without a contact (strain_cap.cpp).
void lastBoxPass(WorldState& w);

}  // namespace crease
