// The global step (DESIGN 1.3.1, solver.global = "direct"): prefactored tension and bending
// blocks make paper stiff at a game's budget of 1 substep x 2 iterations, where the coloured
// sweeps alone leave the cantilever hanging straight down and the poster stretched like rubber.
#include <catch2/catch.hpp>
#include <cmath>

#include "engine/src/world_state.hpp"
#include "test_support.hpp"
#include "tools/reference/elastica.hpp"

using namespace crease;

namespace {

// The cantilever scene (10 cm free, 3.85 cm wide, equilateral) with `rows` rows along its free
// length at alpha = q L^3 / B, settled 8 s at damping 2 and 1 x 2: its tip drop over the elastica's.
double cantileverDropRatio(int rows, double alpha, const std::string& global,
                           const std::string& method = "colored-gs") {
  const double dz = 0.1 / rows, dx = 2 * dz / std::sqrt(3.0);
  const int columns = int(std::lround(0.03849 / dx)) + 1;
  const Metrics m = test::runSceneFile(
      "cantilever.json",
      {"duration=8", "solver={\"damping\":2,\"global\":\"" + global + "\",\"method\":\"" + method + "\"}",
       "sheet.material.density=" + std::to_string(alpha * 3e-4 / (9.81 * 1e-3)),
       "sheet.grid.resolution=[" + std::to_string(columns) + "," + std::to_string(rows + 2) + "]",
       "sheet.grid.size=[" + std::to_string((columns - 1) * dx) + "," + std::to_string((rows + 1) * dz) + "]"});
  REQUIRE(m.finite);
  CHECK(m.globalSolve == global);
  return m.maxDrop / (0.1 * reference::elasticaTipDrop(alpha));
}

Metrics poster(int n, const std::string& global, int threads = 1, double duration = 2) {
  const std::string size = std::to_string(0.01 * (n - 1));
  return test::runSceneFile("hang.json",
                            {"sheet.grid.resolution=[" + std::to_string(n) + "," + std::to_string(n) + "]",
                             "sheet.grid.size=[" + size + "," + size + "]", "duration=" + std::to_string(duration),
                             "solver={\"global\":\"" + global + "\"}"},
                            threads);
}

}  // namespace

TEST_CASE("global step: the cantilever hangs as the elastica at 1 x 2, whatever the mesh", "[physics][global]") {
  // Measured: alpha 3 +2.5% at 14 rows, +2.7% at 100; alpha 1 +5.7%; alpha 6 -4.1%. Without the
  // global step the 50-row strip hangs straight down (+190% at alpha 3).
  for (const int rows : {14, 50}) {
    const double a3 = cantileverDropRatio(rows, 3, "direct");
    INFO(rows << " rows: drop / elastica " << a3 << " at alpha 3");
    CHECK(a3 == Approx(1).margin(0.05));
    if (rows == 14) {
      CHECK(cantileverDropRatio(rows, 1, "direct") == Approx(1).margin(0.10));
      CHECK(cantileverDropRatio(rows, 6, "direct") == Approx(1).margin(0.05));
    }
  }
  CHECK(cantileverDropRatio(50, 3, "off") > 2);
  // The other sweeps' layouts leave the covered stencils out too (measured +2.5% each).
  CHECK(cantileverDropRatio(14, 3, "direct", "serial-gs") == Approx(1).margin(0.05));
  CHECK(cantileverDropRatio(14, 3, "direct", "jacobi") == Approx(1).margin(0.05));
}

TEST_CASE("global step: the 1.27 m poster hung by two corners stays inextensible at 1 x 2", "[physics][global]") {
  const Metrics direct = poster(128, "direct"), off = poster(128, "off");
  // Measured: direct 0.0045 / 0.042, off 0.47 / 1.9.
  INFO("RMS / max edge strain: direct " << direct.rmsEdgeStrain << " / " << direct.maxEdgeStrain << ", off "
                                        << off.rmsEdgeStrain << " / " << off.maxEdgeStrain);
  CHECK(direct.globalSolve == "direct");
  CHECK(direct.globalFactorizations == 2);  // one factor a block: nothing changed while it ran
  CHECK(direct.rmsEdgeStrain < 0.01);
  CHECK(direct.maxEdgeStrain < 0.10);
  CHECK(off.rmsEdgeStrain > 0.2);
}

TEST_CASE("global step: the same bits at 1, 2 and 3 threads", "[determinism][global]") {
  // 160 x 160: over 8192 edges a colour, so the hard-edge sweeps run on several threads.
  const uint64_t one = poster(160, "direct", 1, 0.25).stateHash;
  CHECK(poster(160, "direct", 2, 0.25).stateHash == one);
  CHECK(poster(160, "direct", 3, 0.25).stateHash == one);
}

TEST_CASE("global step: pins, handles, damage and h refactor the blocks, and only they do", "[unit][global]") {
  World world;
  SolverSettings solver;
  solver.global = GlobalSolve::kDirect;
  REQUIRE(world.setSolver(solver).ok());
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 11));
  desc.systems |= kSystemPlasticity | kSystemDamage;
  SheetId sheet;
  REQUIRE(world.addSheet(desc, &sheet).ok());
  const uint32_t corner[] = {0};
  REQUIRE(world.pin(sheet, corner).ok());
  const auto factorizations = [&] { return world.info().globalFactorizations; };
  REQUIRE(world.step(1.0f / 60).ok());
  CHECK(world.info().globalSolve == GlobalSolve::kDirect);
  CHECK(factorizations() == 2);
  REQUIRE(world.step(1.0f / 60).ok());
  CHECK(factorizations() == 2);  // nothing changed
  REQUIRE(world.step(1.0f / 30).ok());
  CHECK(factorizations() == 3);  // a new h: the bending block (the tension block's matrix has no h)
  const uint32_t other[] = {120};
  REQUIRE(world.pin(sheet, other).ok());
  REQUIRE(world.step(1.0f / 30).ok());
  CHECK(factorizations() == 5);  // a pin rebakes: both blocks anew
  HandleDesc handle;
  handle.sheet = sheet;
  handle.particles = {60};
  handle.release = float(world.time()) + 0.04f;
  REQUIRE(world.addHandle(handle, nullptr).ok());
  REQUIRE(world.step(1.0f / 30).ok());
  CHECK(factorizations() == 7);  // a handle rebakes too
  REQUIRE(world.step(1.0f / 30).ok());  // released: its particle is free again, without a bake
  CHECK(factorizations() == 9);
  // Damage raises a stencil's compliance: the bending block refactors.
  stateOf(world).stencils.compliance[stateOf(world).globalStep.stencilBegin] *= 2;
  REQUIRE(world.step(1.0f / 30).ok());
  CHECK(factorizations() == 10);
}

TEST_CASE("global step: the sparser ordering is chosen, for a strip and for a 128 x 128 sheet", "[unit][global]") {
  // The solves read L twice per block and iteration: its fill is their cost. Measured nonzeros of
  // L at 128 x 128: bending 1.14 M with METIS, 1.61 M with Eigen's AMD; tension 0.49 M, 0.51 M.
  World world;
  SolverSettings solver;
  solver.global = GlobalSolve::kDirect;
  REQUIRE(world.setSolver(solver).ok());
  SheetId sheet;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(1.27f, 128)), &sheet).ok());
  REQUIRE(world.step(1.0f / 60).ok());
  const GlobalStep& g = stateOf(world).globalStep;
  REQUIRE(g.bending);
  REQUIRE(g.tension);
  CHECK(g.bending->matrixL().nestedExpression().nonZeros() < 1'300'000);
  CHECK(g.tension->matrixL().nestedExpression().nonZeros() < 500'000);
  // The cantilever's strip (247 unknowns): AMD's 1979 and 3560 against METIS's 2260 and 4467.
  World strip;
  REQUIRE(strip.setSolver(solver).ok());
  GridDesc grid = test::squareGrid(0, 0);
  grid.sizeX = 0.03849f, grid.sizeZ = 0.1041667f, grid.resolutionX = 9, grid.resolutionZ = 26;
  grid.pattern = GridPattern::kEquilateral;
  REQUIRE(strip.addSheet(test::gridSheet(grid), &sheet).ok());
  REQUIRE(strip.step(1.0f / 60).ok());
  CHECK(stateOf(strip).globalStep.tension->matrixL().nestedExpression().nonZeros() < 2100);
  CHECK(stateOf(strip).globalStep.bending->matrixL().nestedExpression().nonZeros() < 4000);
}

TEST_CASE("global step: a restored snapshot continues bit-identically", "[determinism][global]") {
  const Scene scene = loadScene(test::scenePath("seed_fold.json"), {"solver.global=\"direct\"", "duration=0.5"});
  World a, b;
  const SheetId sheet = buildWorld(scene, a);
  buildWorld(scene, b);
  for (int k = 0; k < 20; ++k) REQUIRE(a.step(scene.dt).ok());
  std::vector<std::byte> snap(a.snapshotSize());
  REQUIRE(a.snapshot(snap).ok());
  for (int k = 0; k < 10; ++k) REQUIRE(a.step(scene.dt).ok());
  REQUIRE(b.restore(snap).ok());
  for (int k = 0; k < 10; ++k) REQUIRE(b.step(scene.dt).ok());
  CHECK(a.stateHash() == b.stateHash());
  CHECK(b.info().globalSolve == GlobalSolve::kDirect);
  CHECK(a.measure(sheet).maxDamage > 0);
  CHECK(b.info().globalFactorizations > 12);  // damage refactored the bending block on the way
}

TEST_CASE("global step: a compliant sheet is swept, and says so", "[unit][global]") {
  const Metrics m = test::runSceneFile("hang.json", {"duration=0.1", "solver.global=\"direct\"",
                                                     "sheet.material.stretch_compliance=1e-3"});
  CHECK(m.globalSolve == "off");
  CHECK(m.globalFactorizations == 0);
}
