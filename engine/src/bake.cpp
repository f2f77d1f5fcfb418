// The bake: colours the constraint graph and lays the stores out in colours and bands (when
// the sheets or the method's ordering change), then sets the bending compliance from the pins
// and builds the tethers and Jacobi's adjacency (when the pins or the method change too).
// Runs before a step whenever the world changed so (WorldState::needsBake).
#include <algorithm>
#include <numeric>

#include "engine/src/world_internal.hpp"
#include "systems/bending_kernel.hpp"
#include "systems/simd.hpp"
#include "systems/tether_system.hpp"

namespace crease {

namespace {

// The banded layout of a colouring (SweepRanges) and the store order that realises it. A
// constraint that reaches past the next band (a refined sheet's, whose new particles come
// last) joins the overflow set; false when more than 1/16 of them do (the caller then uses
// one band). The colouring covers the constraints not marked `late`; those go to the late
// set, last.
template <size_t N>
bool bandedLayout(const Colouring& c, std::span<const std::array<uint32_t, N>> constraints,
                  std::span<const uint8_t> late, uint32_t bandSize, int bands, SweepRanges* ranges,
                  std::vector<uint32_t>* order) {
  const int evenBands = (bands + 1) / 2;
  const auto slotOf = [&](uint32_t band) { return band % 2 == 0 ? band / 2 : uint32_t(evenBands) + band / 2; };
  const uint32_t colours = uint32_t(c.colours), overflowKey = uint32_t(bands) * colours;
  const bool hasLate = c.order.size() < constraints.size();
  std::vector<uint32_t> key(constraints.size());
  size_t crossing = 0;  // constraints past the next band
  for (size_t r = 0; r + 1 < c.colourStart.size(); ++r)
    for (uint32_t k = c.colourStart[r]; k < c.colourStart[r + 1]; ++k) {
      const uint32_t i = c.order[k];
      if (int(r) >= c.colours) {
        key[i] = overflowKey;
        continue;
      }
      const auto [lo, hi] = std::minmax_element(constraints[i].begin(), constraints[i].end());
      const uint32_t band = *lo / bandSize;
      const bool crosses = *hi / bandSize > band + 1;
      crossing += crosses;
      key[i] = crosses ? overflowKey : slotOf(band) * colours + uint32_t(r);
    }
  if (16 * crossing > constraints.size()) return false;
  const bool hasOverflow = c.hasOverflow || crossing > 0;
  const uint32_t lateKey = overflowKey + (hasOverflow ? 1 : 0);
  for (size_t i = 0; i < late.size(); ++i)
    if (late[i]) key[i] = lateKey;
  // Counting sort by key, stable: within a range the constraints keep their order.
  ranges->start.assign(lateKey + (hasLate ? 2 : 1), 0);
  for (uint32_t k : key) ++ranges->start[k + 1];
  for (size_t r = 1; r < ranges->start.size(); ++r) ranges->start[r] += ranges->start[r - 1];
  std::vector<uint32_t> cursor(ranges->start.begin(), ranges->start.end() - 1);
  order->resize(constraints.size());
  for (uint32_t i = 0; i < key.size(); ++i) (*order)[cursor[key[i]]++] = i;
  ranges->colours = c.colours;
  ranges->hasOverflow = hasOverflow;
  ranges->hasLate = hasLate;
  ranges->lowerBound = c.lowerBound;
  ranges->bands = bands;
  ranges->evenBands = evenBands;
  return true;
}

// The topology's own constraint order (mesh order): by edge, or by a stencil's hinge edge,
// (min, max); the store's indices in that order.
template <size_t N>
std::vector<uint32_t> meshOrder(const std::vector<std::array<uint32_t, N>>& c) {
  const auto key = [&](uint32_t i) { return std::pair(std::min(c[i][0], c[i][1]), std::max(c[i][0], c[i][1])); };
  std::vector<uint32_t> order(c.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
  return order;
}

// The mesh order, or empty when the store is in it already (a first bake); a rebake restores
// it before colouring, so the same world always gets the same layout.
template <size_t N>
std::vector<uint32_t> canonicalOrder(const std::vector<std::array<uint32_t, N>>& c) {
  std::vector<uint32_t> order = meshOrder(c);
  for (uint32_t k = 0; k < order.size(); ++k)
    if (order[k] != k) return order;
  return {};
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
// The colouring ignores pins (every particle counts as written), so pinning and unpinning
// never recolour: a colour whose constraints share no particle shares no written one.
static void layOutConstraints(WorldState& w) {
  StencilStore& ss = w.stencils;
  // Every field of a store, but those not in use (empty).
  const auto permuteStore = [](const std::vector<uint32_t>& order, auto& store) {
    std::remove_cvref_t<decltype(store)>::forEachField(
        [&](Field, auto& field) {
          if (!field.empty()) permute(order, field);
        },
        store);
  };
  const auto permuteStencils = [&](const std::vector<uint32_t>& order) { permuteStore(order, ss); };
  if (const std::vector<uint32_t> order = canonicalOrder(w.edges.particles); !order.empty()) permuteStore(order, w.edges);
  if (const std::vector<uint32_t> order = canonicalOrder(ss.particles); !order.empty()) permuteStencils(order);
  std::vector<uint8_t> global;
  const std::vector<GlobalSheet> globalCovered = globalSheets(w, &global);
  // Every method keeps this layout: serial-gs sweeps it in mesh order through an index
  // (bake), so a change of method never lays the stores out again.
  const std::vector<uint8_t> written(w.particles.size(), 1);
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
  permuteStore(order, w.edges);
  w.bendSweep = layOut(std::span<const std::array<uint32_t, 4>>(ss.particles), written,
                       std::span<const uint8_t>(global), bandSize, bandCount, &order);
  permuteStencils(order);
  buildGlobalStep(w.globalStep, globalCovered, w.particles.size(), w.edges, sweptEnd(w.bendSweep), uint32_t(ss.size()));
  w.strainCap = {};  // its adjacency names the old edge order
}

void bake(WorldState& w) {
  if (w.needsBake & kBakeLayout) layOutConstraints(w);
  setBendingCompliance(w);
  if (w.solver.method == SolverMethod::kJacobi) {
    const uint32_t swept = sweptEnd(w.bendSweep);
    std::vector<uint8_t> written(w.particles.size());
    for (size_t i = 0; i < written.size(); ++i) written[i] = !w.pinned[i];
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
  if (w.solver.method == SolverMethod::kSerialGaussSeidel) {  // its sweep order (substep.cpp)
    w.meshOrderEdges = meshOrder(w.edges.particles);
    w.meshOrderStencils = meshOrder(w.stencils.particles);
    const uint32_t swept = sweptEnd(w.bendSweep);  // not the global step's stencils
    std::erase_if(w.meshOrderStencils, [swept](uint32_t s) { return s >= swept; });
  } else {
    release(w.meshOrderEdges);
    release(w.meshOrderStencils);
  }
  // Tethers for sheets whose stretch the solve holds rigid; only permanent pins anchor them.
  std::vector<TetherSheet> tethered;
  for (SheetRecord& s : w.sheets)
    if (s.stretchRigid(w.solver.method))
      tethered.push_back({s.particleBegin, s.particleBegin + s.particleCount, s.triangles, &s.tetherShape});
  buildTethers(w.particles, w.pinned, tethered, w.tethers);
  w.useAvx2 = w.solver.vectorize && cpuHasAvx2();
  w.needsBake = 0;
}

}  // namespace crease
