// Solver variants: the vector path gives the scalar path's bits; Jacobi is deterministic;
// every method settles to the same shape; colouring does not buy speed with accuracy.
#include <catch2/catch.hpp>

#include "engine/src/world_state.hpp"
#include "systems/simd.hpp"
#include "test_support.hpp"
#include "tools/stress.hpp"

using namespace crease;

namespace {

std::vector<Vec3> settle(const std::vector<std::string>& overrides) {
  const Scene scene = loadScene(test::scenePath("hang.json"), overrides);
  World world;
  const SheetId id = test::runToEnd(scene, world);
  std::vector<Vec3> x(world.particleCount(id));
  REQUIRE(world.copyPositions(id, x).ok());
  return x;
}

double maxDistance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, double(std::hypot(a[i].x - b[i].x, a[i].y - b[i].y, a[i].z - b[i].z)));
  return worst;
}

}  // namespace

TEST_CASE("solver: the AVX2 sweeps give the scalar sweeps' bits", "[determinism][solver][simd]") {
  if (!cpuHasAvx2()) {
    WARN("this CPU has no AVX2: only the scalar path runs here");
    return;
  }
  for (const char* scene : {"hang.json", "drape.json", "cantilever.json"}) {
    INFO(scene);
    const Metrics simd = test::runSceneFile(scene, {"duration=0.5", "solver.vectorize=true"});
    const Metrics scalar = test::runSceneFile(scene, {"duration=0.5", "solver.vectorize=false"});
    CHECK(simd.stateHash == scalar.stateHash);
  }
  // The rubbery swing: a compliant sheet's stencils bend along their normals only.
  const char* rubbery = "sheet.material.stretch_compliance=1";
  CHECK(test::runSceneFile("stress/swing.json", {"duration=0.5", rubbery, "solver.vectorize=true"}).stateHash ==
        test::runSceneFile("stress/swing.json", {"duration=0.5", rubbery, "solver.vectorize=false"}).stateHash);
  // A compliant and an inextensible sheet in one world: the blocks of eight that straddle
  // them mix the two kinds of bending and run the scalar loop.
  auto twoSheets = [](bool vectorize, bool* mixed) {
    World world;
    SolverSettings solver;
    solver.substeps = 2, solver.iterations = 10, solver.vectorize = vectorize;
    REQUIRE(world.setSolver(solver).ok());
    for (const float x : {0.0f, 0.3f}) {
      SheetDesc s = test::gridSheet(test::squareGrid(0.2f, 13, {x, 0.5f, 0.0f}));
      s.material.stretchCompliance = x == 0.0f ? 1.0f : 0.0f;
      SheetId id;
      REQUIRE(world.addSheet(s, &id).ok());
      const uint32_t corners[2] = {156, 168};  // the z-max row's ends
      REQUIRE(world.pin(id, corners).ok());
    }
    for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
    const WorldState& w = stateOf(world);
    const SweepRanges& r = w.bendSweep;
    *mixed = false;
    for (int c = 0; c < r.colours; ++c)  // a change of kind inside a whole block of eight
      for (uint32_t i = r.start[c] + 1; i < r.start[c + 1]; ++i) {
        const uint32_t block = r.start[c] + (i - r.start[c]) / 8 * 8;
        *mixed |= w.stencils.alongNormal[i] != w.stencils.alongNormal[i - 1] && i != block && block + 8 <= r.start[c + 1];
      }
    return world.stateHash();
  };
  bool mixed = false, unused = false;
  CHECK(twoSheets(true, &mixed) == twoSheets(false, &unused));
  CHECK(mixed);
  const std::vector<std::string> big = {"duration=0.2", "sheet.grid.resolution=[96,96]"};
  auto with = [&](const char* v) {
    auto o = big;
    o.push_back(v);
    return o;
  };
  CHECK(test::runSceneFile("drape.json", with("solver.vectorize=true"), 2).stateHash ==
        test::runSceneFile("drape.json", with("solver.vectorize=false"), 1).stateHash);
}

TEST_CASE("solver: jacobi gives the same bits at 1, 2 and 3 threads", "[determinism][solver]") {
  const std::vector<std::string> o = {"duration=0.25", "sheet.grid.resolution=[96,96]", "solver.method=jacobi"};
  const Metrics one = test::runSceneFile("drape.json", o, 1);
  CHECK(one.method == "jacobi");
  CHECK(test::runSceneFile("drape.json", o, 2).stateHash == one.stateHash);
  CHECK(test::runSceneFile("drape.json", o, 3).stateHash == one.stateHash);
}

TEST_CASE("solver: Chebyshev acceleration gives the same bits at 1, 2 and 3 threads", "[determinism][solver]") {
  const std::vector<std::string> o = {"duration=0.25", "sheet.grid.resolution=[96,96]", "solver.chebyshev_rho=0.85"};
  const Metrics one = test::runSceneFile("drape.json", o, 1);
  CHECK(one.stateHash !=
        test::runSceneFile("drape.json", {"duration=0.25", "sheet.grid.resolution=[96,96]", "solver.chebyshev_rho=0"}, 1)
            .stateHash);
  CHECK(test::runSceneFile("drape.json", o, 2).stateHash == one.stateHash);
  CHECK(test::runSceneFile("drape.json", o, 3).stateHash == one.stateHash);
}

TEST_CASE("solver: jacobi and serial-gs settle to the same shape as colored-gs", "[physics][solver]") {
  const std::vector<Vec3> colored = settle({"solver.iterations=100"});
  const std::vector<Vec3> serial = settle({"solver.iterations=100", "solver.method=serial-gs"});
  const std::vector<Vec3> jacobi = settle({"solver.iterations=100", "solver.method=jacobi"});
  CHECK(maxDistance(colored, serial) < 1e-3);  // m, on a 0.2 m sheet
  CHECK(maxDistance(colored, jacobi) < 1e-3);
}

TEST_CASE("solver: after 5 iterations colored-gs leaves a residual within 10% of serial-gs", "[physics][solver]") {
  // Both start from the same mid-fall state of the hanging sheet, then take one step.
  auto residualAfterOneStep = [](SolverMethod method) {
    const Scene scene = loadScene(test::scenePath("hang.json"), {"solver.method=serial-gs"});
    World world;
    const SheetId id = buildWorld(scene, world);
    for (int k = 0; k < 20; ++k) REQUIRE(world.step(scene.dt).ok());
    SolverSettings s = scene.solver;
    s.method = method;
    s.iterations = 5;
    s.substeps = 1;
    REQUIRE(world.setSolver(s).ok());
    REQUIRE(world.step(scene.dt).ok());
    return world.measure(id).rmsEdgeStrain;
  };
  const double colored = residualAfterOneStep(SolverMethod::kColoredGaussSeidel);
  const double serial = residualAfterOneStep(SolverMethod::kSerialGaussSeidel);
  INFO("rms edge strain: colored " << colored << ", serial " << serial);
  CHECK(colored > 0);
  CHECK(colored <= 1.1 * serial);
}

TEST_CASE("solver: plain pbd is deterministic, and its stiffness depends on the iteration count",
          "[determinism][solver][pbd]") {
  const std::vector<std::string> o = {"duration=0.25", "sheet.grid.resolution=[160,160]", "solver.method=pbd"};
  const Metrics one = test::runSceneFile("hang.json", o, 1);
  CHECK(one.method == "pbd");
  CHECK(test::runSceneFile("hang.json", o, 2).stateHash == one.stateHash);
  // The cantilever settles lower with fewer iterations: PBD's bending is as stiff as its
  // iterations make it (and ignores the material's stiffness: 10x softer sags the same).
  auto sag = [](int iterations, const char* stiffness) {
    return test::runSceneFile("cantilever.json", {"duration=3", "solver.damping=4", "solver.method=pbd",
                                                  "solver.iterations=" + std::to_string(iterations),
                                                  std::string("sheet.material.bending_stiffness=") + stiffness})
        .maxDrop;
  };
  const double at50 = sag(50, "3e-4"), at200 = sag(200, "3e-4");
  INFO("pbd tip drop: " << at50 << " m at 50 iterations, " << at200 << " m at 200");
  CHECK(at200 < 0.8 * at50);
  CHECK(sag(50, "3e-5") == Approx(at50).epsilon(1e-3));
}

// Plain PBD solves every edge rigid, so a sheet's compliance must change nothing there: not
// its edges, nor its tethers or its bending's full vector (elsewhere a compliant sheet's
// stencils bend along their normals only, and it has no tethers). When it did, random scene 981 shook:
// a 7 x 3 sheet of 0.0197 m/N pinned at two corners, whose corner between them a handle drags
// past its reach, gained 0.036 J where the stress suite allows 0.011.
TEST_CASE("solver: under plain pbd a compliant sheet gives an inextensible one's bits and survives a handle dragging it past its reach",
          "[determinism][solver][pbd]") {
  // crease_stress --random 1 --seed 981's scene, its numbers rounded to 6 digits.
  const std::string text =
      R"({"name":"random_981","sheet":{"grid":{"size":[0.129631,0.281474],"resolution":[7,3],"pattern":"regular",)"
      R"("origin":[-0.0155927,0.434718,-0.0936179]},"material":{"density":0.288164,"bending_stiffness":2.46155e-05,)"
      R"("stretch_compliance":0.0196623,"friction":0.040944,"yield_curvature":18.925,"weakening":0.755719},)"
      R"("systems":["stretch","bend","box_collision"]},"pins":[{"corner":"top-right"},{"corner":"bottom-left"}],)"
      R"("handles":[{"corner":"bottom-right","keys":[{"t":0,"offset":[0,0,0]},)"
      R"({"t":0.490062,"offset":[0.0365869,0.0675509,0.061689]}]}],)"
      R"("boxes":[{"min":[-0.11204,0.377079,0.164273],"max":[-0.0638655,0.504735,0.21747],"friction":0.628821},)"
      R"({"min":[-0.00672402,0.141745,0.0337336],"max":[0.125914,0.189821,0.113868],"friction":0.896752},)"
      R"({"min":[-0.0172885,0.287786,0.207755],"max":[0.086157,0.382514,0.317333],"friction":0.0210658}],)"
      R"("solver":{"dt":0.00833333,"substeps":3,"iterations":27,"method":"pbd","damping":0.0},"duration":0.258333})";
  const Scene compliant = parseScene(text, "random_981.json");
  const Scene inextensible = parseScene(text, "random_981.json", {"sheet.material.stretch_compliance=0"});
  const StressOutcome outcome = runStress(compliant, kSurvivalLimits, RunOptions{});
  INFO(joinFailures(outcome.survival));
  CHECK(outcome.survival.empty());
  const Metrics rigid = runScene(inextensible, RunOptions{});
  CHECK(outcome.metrics.stateHash == rigid.stateHash);
  CHECK(outcome.metrics.totalEnergy == rigid.totalEnergy);  // no stretch energy either
}
