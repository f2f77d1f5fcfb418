// Refinement while the sheet runs (SheetDesc::refine, engine/src/refine.cpp).
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "crease/world.hpp"
#include "engine/src/sheet_topology.hpp"
#include "engine/src/world_internal.hpp"
#include "systems/bending_kernel.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

// The sheet's own mass (kg): the sum over its free particles of 1 / w.
double mass(const WorldState& w) {
  double m = 0;
  for (size_t i = 0; i < w.particles.size(); ++i) m += 1.0 / double(w.particles.inverseMass(i));
  return m;
}

// The horizontal edges (along x) of a regular n x n grid's row `row`, every other one, as
// slot pairs: their triangles are all distinct.
std::vector<std::array<uint32_t, 2>> rowEdges(uint32_t n, uint32_t row) {
  std::vector<std::array<uint32_t, 2>> edges;
  for (uint32_t i = 0; i + 1 < n; i += 2) edges.push_back({row * n + i, row * n + i + 1});
  return edges;
}

}  // namespace

TEST_CASE("refine: split edges leave a sheet at rest exactly as it was, its mesh sound and its mass kept",
          "[physics][refine]") {
  World world;
  REQUIRE(world.setGravity({0, 0, 0}).ok());
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 7), kSystemStretch | kSystemBend | kSystemPlasticity);
  SheetId id;
  REQUIRE(world.addSheet(desc, &id).ok());
  REQUIRE(world.bake().ok());  // laid out: the new constraints join the overflow sets
  WorldState& w = stateOf(world);
  const double before = mass(w);
  const size_t edges = w.edges.size(), stencils = w.stencils.size();
  // Three interior edges of row 3 (c and d on both sides) and two on the boundary row 0.
  std::vector<std::array<uint32_t, 2>> split = rowEdges(7, 3);
  split.push_back({0, 1});
  split.push_back({2, 3});
  splitEdges(w, 0, split);
  const size_t n = split.size(), interior = 3, boundary = 2;
  CHECK(world.particleCount(id) == 49 + n);
  CHECK(world.triangleCount(id) == 72 + 2 * interior + boundary);
  CHECK(world.topologyVersion(id) == 1);
  CHECK(w.edges.size() == edges + 3 * interior + 2 * boundary);
  CHECK(w.stencils.size() == stencils + 3 * interior + 1 * boundary);  // m-b, m-c, m-d; a boundary split: m-c
  CHECK(mass(w) == Approx(before).epsilon(1e-6));
  // The stores agree with a topology built from scratch from the new triangles.
  std::vector<Vec3> rest(world.particleCount(id));
  std::vector<std::array<uint32_t, 3>> triangles(world.triangleCount(id));
  REQUIRE(world.copyRestPositions(id, rest).ok());
  REQUIRE(world.copyTriangles(id, triangles).ok());
  SheetTopology topo;
  REQUIRE(buildSheetTopology(rest, triangles, &topo).ok());  // manifold, consistently wound, no orphan
  CHECK(topo.edges.size() == w.edges.size());
  CHECK(topo.stencils.size() == w.stencils.size());
  for (size_t s = 0; s < w.stencils.size(); ++s) CHECK(w.stencils.plasticCurvature[s] == w.stencils.restCurvature[s]);
  // At rest it stays at rest: no constraint is violated by the new particles.
  for (int k = 0; k < 20; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  const SheetMeasures m = world.measure(id);
  CHECK(m.maxEdgeStrain < 1e-6);
  CHECK(m.maxSpeed < 1e-6);
  CHECK(m.bendingEnergy < 1e-12);
}

TEST_CASE("refine: a pinned sheet's tethers after splits are those of the refined mesh built afresh",
          "[physics][refine][tethers]") {
  // Two sheets: a flat square (convex: its tether shape is kept across splits) and an L
  // (analysed again), each pinned at two corners and split along a row and the boundary.
  for (const bool lShape : {false, true}) {
    SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 7));
    if (lShape) test::cutSheet(desc, [](float x, float z) { return x < 0.05f || z < 0.05f; });
    const uint32_t pins[] = {0, uint32_t(lShape ? 6 : 48)};
    World refined;
    SheetId id;
    REQUIRE(refined.addSheet(desc, &id).ok());
    REQUIRE(refined.pin(id, pins).ok());
    REQUIRE(refined.bake().ok());
    std::vector<std::array<uint32_t, 2>> split = rowEdges(7, 1);
    split.push_back({2, 3});
    splitEdges(stateOf(refined), 0, split);
    CHECK(stateOf(refined).sheets[0].tetherShape.analysed == !lShape);  // a square's shape is kept
    REQUIRE(refined.bake().ok());
    SheetDesc again;
    again.positions.resize(refined.particleCount(id));
    again.triangles.resize(refined.triangleCount(id));
    REQUIRE(refined.copyRestPositions(id, again.positions).ok());
    REQUIRE(refined.copyTriangles(id, again.triangles).ok());
    World fresh;
    SheetId freshId;
    REQUIRE(fresh.addSheet(again, &freshId).ok());
    REQUIRE(fresh.pin(freshId, pins).ok());
    REQUIRE(fresh.bake().ok());
    const TetherStore &a = stateOf(refined).tethers, &b = stateOf(fresh).tethers;
    REQUIRE(a.size() > 0);
    CHECK(a.particle == b.particle);
    CHECK(a.anchor == b.anchor);
    CHECK(a.length == b.length);
    CHECK(a.groupStart == b.groupStart);
  }
}

TEST_CASE("refine: a split keeps the crease angle of the plastic folds it cuts and borders", "[physics][refine]") {
  // A 9 x 9 sheet given a 90 degree plastic fold along its middle row (z = 0.05), settled
  // without gravity; then the fold's hinges are split, and the sheet settles again.
  World world;
  REQUIRE(world.setGravity({0, 0, 0}).ok());
  SolverSettings solver;
  solver.substeps = 4, solver.iterations = 20, solver.damping = 5;
  REQUIRE(world.setSolver(solver).ok());
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 9), kSystemStretch | kSystemBend | kSystemPlasticity);
  desc.material.yieldCurvature = 1e6f;  // no further yield
  SheetId id;
  REQUIRE(world.addSheet(desc, &id).ok());
  WorldState& w = stateOf(world);
  StencilStore& ss = w.stencils;
  const auto r = [&](uint32_t i) { return w.particles.rest[i].cast<double>().eval(); };
  int folded = 0;
  for (size_t s = 0; s < ss.size(); ++s) {
    const auto& q = ss.particles[s];
    if (std::abs(r(q[0]).z() - 0.05) > 1e-6 || std::abs(r(q[1]).z() - 0.05) > 1e-6) continue;
    const double theta = std::numbers::pi / 2;
    ss.plasticCurvature[s] = float(theta / ss.hingeHeight[s]);
    const auto& K = ss.K[s];
    ss.restVector[s] = foldedRestVector<double>({K[0], K[1], K[2], K[3]}, r(q[0]), r(q[1]), r(q[2]), r(q[3]), theta).cast<float>();
    ++folded;
  }
  REQUIRE(folded == 8);
  const std::array<float, 4> line = {0, 0.05f, 0.1f, 0.05f};
  for (int k = 0; k < 240; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  const double angle = world.foldAngleDeg(id, line);
  INFO("folded to " << angle << " deg");
  REQUIRE(angle > 60);
  splitEdges(w, 0, rowEdges(9, 4));  // four of the eight fold hinges: halves of each, borders of the rest
  REQUIRE(world.topologyVersion(id) == 1);
  for (int k = 0; k < 240; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  CHECK(world.foldAngleDeg(id, line) == Approx(angle).margin(0.5));
  CHECK(world.creaseOffset(id, line) == Approx(0).margin(1e-6));  // what yielded is still on the line only
  CHECK(world.measure(id).maxEdgeStrain < 1e-3);
}

TEST_CASE("refine: longest-edge bisection keeps the grid's right isosceles triangles right isosceles",
          "[physics][refine]") {
  const Scene scene = loadScene(test::scenePath("drape.json"), {"sheet.refine.enabled=true", "duration=1"});
  World world;
  const SheetId id = buildWorld(scene, world);
  for (int64_t k = 0; k < scene.steps; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).refinements > 100);
  std::vector<Vec3> rest(world.particleCount(id));
  std::vector<std::array<uint32_t, 3>> triangles(world.triangleCount(id));
  REQUIRE(world.copyRestPositions(id, rest).ok());
  REQUIRE(world.copyTriangles(id, triangles).ok());
  double smallest = 180;
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = rest[t[k]], b = rest[t[(k + 1) % 3]], c = rest[t[(k + 2) % 3]];
      const Eigen::Vector3d u(b.x - a.x, b.y - a.y, b.z - a.z), v(c.x - a.x, c.y - a.y, c.z - a.z);
      smallest = std::min(smallest, std::acos(u.normalized().dot(v.normalized())) * 180 / std::numbers::pi);
    }
  CHECK(smallest >= 45.0 - 1e-3);  // halves of a right isosceles triangle are right isosceles
}

TEST_CASE("refine: a plastic sheet refines only where it bends past its yield curvature", "[physics][refine]") {
  // A 10 cm sheet rolled onto a cylinder of curvature 40 1/m (0.5 rad across each edge): an
  // elastic sheet splits the edges across the roll; a plastic one only if it yields there.
  const auto splitsAfterAStep = [](uint32_t systems, float yieldCurvature) {
    World world;
    REQUIRE(world.setGravity({0, 0, 0}).ok());
    SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 9), systems);
    desc.material.yieldCurvature = yieldCurvature;
    desc.refine.enabled = true;
    SheetId id;
    REQUIRE(world.addSheet(desc, &id).ok());
    const float radius = 1 / 40.0f;
    for (Vec3f& x : stateOf(world).particles.position)
      x = Vec3f(radius * std::sin(x.x() / radius), radius * (1 - std::cos(x.x() / radius)), x.z());
    REQUIRE(world.step(1.0f / 60.0f).ok());
    return world.measure(id).refinements;
  };
  const uint32_t elastic = kSystemStretch | kSystemBend, plastic = elastic | kSystemPlasticity;
  CHECK(splitsAfterAStep(elastic, 10) > 0);
  CHECK(splitsAfterAStep(plastic, 100) == 0);  // below yield: the roll stays coarse
  CHECK(splitsAfterAStep(plastic, 20) > 0);
}

// In bands, swept in parallel: tagged for the TSan run too.
TEST_CASE("refine: runs are bit-identical at 1 and 2 threads on a sheet large enough to sweep in parallel",
          "[physics][refine][determinism]") {
  const auto run = [](int threads) {
    return test::runSceneFile("drape.json", {"sheet.refine.enabled=true", "sheet.grid.resolution=[160,160]", "duration=0.25"},
                              threads);
  };
  const Metrics one = run(1), two = run(2);
  REQUIRE(one.refinements > 100);
  CHECK(one.particlesEnd == 160 * 160 + one.refinements);
  CHECK(two.refinements == one.refinements);
  CHECK(two.stateHash == one.stateHash);
}

TEST_CASE("refine: a fresh world restores a refined world's snapshot (its splits replayed) and goes on bit for bit",
          "[physics][refine]") {
  const Scene scene = loadScene(test::scenePath("fold_across.json"), {"sheet.refine.enabled=true"});
  World a;
  const SheetId id = buildWorld(scene, a);
  for (int k = 0; k < 50; ++k) REQUIRE(a.step(scene.dt).ok());  // 0.83 s: folding over, refining
  REQUIRE(a.measure(id).refinements > 20);
  std::vector<std::byte> snapshot(a.snapshotSize());
  REQUIRE(a.snapshot(snapshot).ok());
  for (int k = 0; k < 20; ++k) REQUIRE(a.step(scene.dt).ok());
  World b;
  const SheetId same = buildWorld(scene, b);
  for (int k = 0; k < 3; ++k) REQUIRE(b.step(scene.dt).ok());  // the first of a's splits: replayed are the rest
  REQUIRE(b.measure(same).refinements < a.measure(id).refinements);
  REQUIRE(b.restore(snapshot).ok());
  CHECK(b.particleCount(same) == 144 + size_t(b.measure(same).refinements));
  for (int k = 0; k < 20; ++k) REQUIRE(b.step(scene.dt).ok());
  CHECK(b.stateHash() == a.stateHash());
  CHECK(b.measure(same).refinements == a.measure(id).refinements);
  CHECK(b.topologyVersion(same) > 0);
  // A corrupted copy is refused before anything is replayed: the world is left as it was.
  World c;
  const SheetId third = buildWorld(scene, c);
  std::vector<std::byte> bad = snapshot;
  bad.back() ^= std::byte{1};
  CHECK_FALSE(c.restore(bad).ok());
  CHECK(c.particleCount(third) == 144);
}

TEST_CASE("refine: a snapshot from before a split is refused after it, and the world is left as it was",
          "[physics][refine]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 7)), &id).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<std::byte> before(world.snapshotSize());
  REQUIRE(world.snapshot(before).ok());
  splitEdges(stateOf(world), 0, rowEdges(7, 3));
  REQUIRE(world.step(1.0f / 60.0f).ok());
  const uint64_t hash = world.stateHash();
  const Status s = world.restore(before);
  CHECK_FALSE(s.ok());
  CHECK(world.stateHash() == hash);
  CHECK(world.particleCount(id) == 49 + 3);
  // Its own snapshot, taken after the split, restores and continues bit for bit.
  std::vector<std::byte> after(world.snapshotSize());
  REQUIRE(world.snapshot(after).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  const uint64_t next = world.stateHash();
  REQUIRE(world.restore(after).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  CHECK(world.stateHash() == next);
}

TEST_CASE("refine: laying a refined sheet out again keeps its bands, the far-reaching constraints in the overflow set",
          "[physics][refine]") {
  const Scene scene = loadScene(test::scenePath("drape.json"), {"sheet.refine.enabled=true", "sheet.grid.resolution=[160,160]",
                                                                "duration=0.25"});
  World world;
  const SheetId id = buildWorld(scene, world);
  for (int64_t k = 0; k < scene.steps; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).refinements > 100);
  WorldState& w = stateOf(world);
  const int bands = w.stretchSweep.bands;
  REQUIRE(bands > 1);
  w.needsBake |= kBakeLayout;  // as adding or removing a sheet does
  REQUIRE(world.bake().ok());
  CHECK(w.stretchSweep.bands == bands);
  CHECK(w.bendSweep.bands == bands);
  CHECK(world.info().stretchOverflow > 0);
  const uint64_t hash = world.stateHash();
  REQUIRE(world.step(scene.dt).ok());
  CHECK(world.measure(id).finite);
  CHECK(world.stateHash() != hash);
}
