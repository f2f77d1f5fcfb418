// Constraint colouring (DESIGN 2): no colour has two constraints sharing a written particle.
#include <catch2/catch.hpp>
#include <memory>
#include <set>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "systems/colouring_system.hpp"
#include "test_support.hpp"
#include "tools/scene.hpp"

using namespace crease;

namespace {

template <size_t N>
void checkValid(const std::vector<std::array<uint32_t, N>>& constraints, const std::vector<uint8_t>& written,
                const Colouring& c) {
  REQUIRE(c.order.size() == constraints.size());
  std::set<uint32_t> seen(c.order.begin(), c.order.end());
  CHECK(seen.size() == constraints.size());  // every constraint exactly once
  for (size_t r = 0; r < c.rangeCount(); ++r) {
    if (c.hasOverflow && r == c.rangeCount() - 1) continue;  // solved serially
    std::set<uint32_t> touched;
    for (uint32_t k = c.colourStart[r]; k < c.colourStart[r + 1]; ++k)
      for (uint32_t p : constraints[c.order[k]])
        if (written[p]) CHECK(touched.insert(p).second);
  }
}

std::unique_ptr<World> gridWorld(GridPattern pattern, int n) {
  auto world = std::make_unique<World>();
  World& w = *world;
  GridDesc d = test::squareGrid(0.2f, n);
  d.pattern = pattern;
  SheetId id;
  REQUIRE(w.addSheet(test::gridSheet(d), &id).ok());
  const uint32_t corner = 0;
  REQUIRE(w.pin(id, std::span<const uint32_t>(&corner, 1)).ok());
  return world;
}

}  // namespace

TEST_CASE("colouring: every grid pattern is coloured validly", "[unit][colouring]") {
  for (GridPattern pattern : {GridPattern::kRegular, GridPattern::kAlternating, GridPattern::kEquilateral}) {
    const auto w = gridWorld(pattern, 17);
    const WorldState& s = stateOf(*w);
    std::vector<uint8_t> written(s.particles.size());
    for (size_t i = 0; i < written.size(); ++i) written[i] = !s.pinned[i];
    checkValid(s.edges.particles, written, colourConstraints(std::span<const std::array<uint32_t, 2>>(s.edges.particles), written));
    checkValid(s.stencils.particles, written,
               colourConstraints(std::span<const std::array<uint32_t, 4>>(s.stencils.particles), written));
  }
}

TEST_CASE("colouring: the world's sweeps are contiguous colour ranges with no shared particle", "[unit][colouring]") {
  const auto w = gridWorld(GridPattern::kRegular, 21);
  REQUIRE(w->bake().ok());
  const WorldInfo info = w->info();
  const WorldState& s = stateOf(*w);
  CHECK(info.stretchColours >= 6);  // lower bound: six edges meet at an interior particle
  for (size_t r = 0; r + 1 < s.stretchSweep.start.size(); ++r) {
    std::set<uint32_t> touched;
    for (uint32_t e = s.stretchSweep.start[r]; e < s.stretchSweep.start[r + 1]; ++e)
      for (uint32_t p : s.edges.particles[e])
        if (!s.pinned[p]) CHECK(touched.insert(p).second);
  }
  CHECK(s.stretchSweep.start.back() == s.edges.size());
  CHECK(s.bendSweep.start.back() == s.stencils.size());
}

namespace {

// A world's sweep layout is valid: every range of one band and colour has no written particle
// twice, and within each half (even bands, odd bands) no written particle is reached from two
// bands, so a half's bands may run at once.
template <size_t N>
void checkLayout(const std::vector<std::array<uint32_t, N>>& constraints, const SweepRanges& r,
                 const std::vector<uint8_t>& pinned) {
  REQUIRE(r.start.back() == constraints.size());
  for (auto [first, last] : {std::pair{0, r.evenBands}, std::pair{r.evenBands, r.bands}}) {
    std::vector<int> bandOf(pinned.size(), -1);
    for (int slot = first; slot < last; ++slot)
      for (int k = 0; k < r.colours; ++k) {
        std::set<uint32_t> touched;
        for (uint32_t c = r.start[r.range(slot, k)]; c < r.start[r.range(slot, k) + 1]; ++c)
          for (uint32_t p : constraints[c]) {
            if (pinned[p]) continue;
            CHECK(touched.insert(p).second);
            CHECK((bandOf[p] == -1 || bandOf[p] == slot));
            bandOf[p] = slot;
          }
      }
  }
}

}  // namespace

TEST_CASE("colouring: large sheets are laid out in bands whose halves share no particle", "[unit][colouring]") {
  for (GridPattern pattern : {GridPattern::kRegular, GridPattern::kAlternating, GridPattern::kEquilateral}) {
    const auto w = gridWorld(pattern, 160);
    REQUIRE(w->bake().ok());
    const WorldInfo info = w->info();
    const WorldState& s = stateOf(*w);
    INFO("pattern " << int(pattern));
    CHECK(s.stretchSweep.bands == 6);  // 25,600 particles in bands of about 4,096
    CHECK(s.bendSweep.bands == 6);
    CHECK(info.bendColours <= 17);
    checkLayout(s.edges.particles, s.stretchSweep, s.pinned);
    checkLayout(s.stencils.particles, s.bendSweep, s.pinned);
  }
}

TEST_CASE("colouring: a constraint that finds no free colour goes to the overflow set", "[unit][colouring]") {
  // 70 edges sharing particle 0: at most 64 colours, the rest overflow.
  std::vector<std::array<uint32_t, 2>> star;
  for (uint32_t k = 1; k <= 70; ++k) star.push_back({0, k});
  std::vector<uint8_t> written(71, 1);
  const Colouring c = colourConstraints(std::span<const std::array<uint32_t, 2>>(star), written);
  CHECK(c.colours == Colouring::kMaxColours);
  CHECK(c.hasOverflow);
  CHECK(c.colourStart.back() - c.colourStart[c.colours] == 6);
  checkValid(star, written, c);
  // Pinned particles take no slot: pin the hub and everything fits in one colour.
  written[0] = 0;
  const Colouring pinnedHub = colourConstraints(std::span<const std::array<uint32_t, 2>>(star), written);
  CHECK(pinnedHub.colours == 1);
  CHECK_FALSE(pinnedHub.hasOverflow);
}

TEST_CASE("colouring: a rebake gives the same layout (the world's snapshots stay its own)", "[unit][colouring]") {
  const auto w = gridWorld(GridPattern::kAlternating, 160);  // banded
  REQUIRE(w->bake().ok());
  const WorldState& s = stateOf(*w);
  const auto edges = s.edges.particles;
  const auto stencils = s.stencils.particles;
  std::vector<std::byte> saved(w->snapshotSize());
  REQUIRE(w->snapshot(saved).ok());
  SheetId id{0, 0};
  REQUIRE(w->unpin(id, {}).ok());  // nothing to unpin, but it asks for a rebake
  REQUIRE(w->bake().ok());
  CHECK(s.edges.particles == edges);
  CHECK(s.stencils.particles == stencils);
  CHECK(w->restore(saved).ok());
}

TEST_CASE("colouring: edges under a tenth of their sheet's mean are solved last, and the slivers end exact",
          "[unit][colouring][stress]") {
  // Grids have no such edges: their layout and bits are as before.
  const auto grid = gridWorld(GridPattern::kRegular, 21);
  REQUIRE(grid->bake().ok());
  CHECK(grid->info().stretchLate == 0);
  CHECK_FALSE(stateOf(*grid).stretchSweep.hasLate);

  // The stress suite's slivers (every other column 0.1 mm from its neighbour, 2 cm cells),
  // alone and beside a 160 x 160 grid, which makes the world banded.
  const Scene scene = loadScene(test::scenePath("stress/slivers.json"));
  for (const bool banded : {false, true}) {
    INFO((banded ? "beside a grid" : "alone"));
    World world;
    buildWorld(scene, world);
    SheetId other;
    if (banded) REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.2f, 160)), &other).ok());
    REQUIRE(world.bake().ok());
    const WorldInfo info = world.info();
    const WorldState& s = stateOf(world);
    const SweepRanges& r = s.stretchSweep;
    REQUIRE(r.hasLate);
    CHECK(r.bands == (banded ? 6 : 1));
    checkLayout(s.edges.particles, r, s.pinned);
    const size_t lateBegin = r.start[r.lateRange()];
    CHECK(r.start[r.lateRange() + 1] == s.edges.size());
    size_t shortEdges = 0;
    for (size_t e = 0; e < s.edges.size(); ++e) {
      const bool isShort = s.edges.restLength[e] < 1e-3f;
      shortEdges += isShort;
      CHECK(isShort == (e >= lateBegin));  // the late set is exactly the 0.1 mm edges
    }
    CHECK(shortEdges == 10 * 21);  // ten slivers, 21 rows
    CHECK(info.stretchLate == shortEdges);
    size_t counted = 0;
    for (uint32_t n : info.stretchColourSizes) counted += n;
    CHECK(counted == info.edges);
  }

  // Solved after the bending sweep, they end the run 1.4% strained; in the colours they ended
  // at 47% (docs/solver.md, "Sliver late set").
  World run;
  CHECK(run.measure(test::runToEnd(scene, run)).maxEdgeStrain < 0.05);
}

TEST_CASE("colouring: pins, handles and any change of method keep the layout, and info() bakes nothing",
          "[unit][colouring]") {
  // A game pins, grabs and lets go at any time: none of it may recolour or reorder the stores
  // (the hitch benchmark, BM_Hitch, times the step after each).
  auto w = gridWorld(GridPattern::kRegular, 21);
  CHECK(w->info().stretchColours == 0);  // not baked yet, and a query does not bake
  CHECK(stateOf(*w).needsBake != 0);
  REQUIRE(w->bake().ok());
  CHECK(w->info().stretchColours >= 6);
  const WorldState& s = stateOf(*w);
  const auto edges = s.edges.particles;
  const auto stencils = s.stencils.particles;
  const auto ranges = s.stretchSweep.start;
  const auto same = [&] {
    REQUIRE(w->step(1.0f / 60).ok());
    CHECK(s.edges.particles == edges);
    CHECK(s.stencils.particles == stencils);
    CHECK(s.stretchSweep.start == ranges);
  };
  const uint32_t middle[] = {220};
  REQUIRE(w->pin(SheetId{0, 0}, middle).ok());
  CHECK(s.needsBake == kBakePins);
  same();
  REQUIRE(w->unpin(SheetId{0, 0}, middle).ok());
  same();
  HandleDesc h;
  h.sheet = SheetId{0, 0};
  h.particles = {100};
  HandleId handle;
  REQUIRE(w->addHandle(h, &handle).ok());
  CHECK(s.needsBake == 0);
  same();
  REQUIRE(w->removeHandle(handle).ok());
  CHECK(s.needsBake == 0);
  SolverSettings pbd;
  pbd.method = SolverMethod::kPbd;
  REQUIRE(w->setSolver(pbd).ok());
  CHECK(s.needsBake == kBakePins);
  same();
  SolverSettings serial;  // sweeps mesh order through an index: the same layout
  serial.method = SolverMethod::kSerialGaussSeidel;
  REQUIRE(w->setSolver(serial).ok());
  CHECK(s.needsBake == kBakePins);
  same();
  CHECK(s.meshOrderEdges.size() == s.edges.size());
  SolverSettings jacobi;
  jacobi.method = SolverMethod::kJacobi;
  REQUIRE(w->setSolver(jacobi).ok());
  CHECK(s.needsBake == kBakePins);
  same();
  CHECK(s.meshOrderEdges.empty());
}
