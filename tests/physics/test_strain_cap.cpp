// The strain cap (SolverSettings::strainCap): after a substep's iterations, edges outside
// [(1 - c) L, (1 + c) L] are projected to the bound, with the contacts, pass after pass.
#include <catch2/catch.hpp>

#include <cmath>

#include "engine/src/world_state.hpp"
#include "systems/stretch_system.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("strain cap: puts an edge outside the cap on its bound", "[unit][strain-cap]") {
  // Three particles on a line, the middle one pinned: the left edge stretched to twice its
  // length, the right one crushed to half of it.
  ParticleStore ps;
  ps.resize(3);
  const Vec3f at[3] = {{-2, 0, 0}, {0, 0, 0}, {0.5f, 0, 0}};
  for (int i = 0; i < 3; ++i) ps.predicted[i] = Vec4f(at[i].x(), at[i].y(), at[i].z(), i == 1 ? 0.0f : 1.0f);
  EdgeStore es;
  es.particles = {{0, 1}, {1, 2}};
  es.restLength = {1.0f, 1.0f};
  const auto length = [&](int e) {
    return (ps.predicted[es.particles[e][0]].head<3>() - ps.predicted[es.particles[e][1]].head<3>()).norm();
  };
  const auto capAll = [&](bool rigid) { return capEdge(es, ps, 0, 0.3f, rigid) + capEdge(es, ps, 1, 0.3f, rigid); };
  // The excess is what lay outside the bounds: 2 - 1.3 and 0.7 - 0.5.
  CHECK(capAll(false) == Approx(0.9f));
  CHECK(length(0) == Approx(1.3f));
  CHECK(length(1) == Approx(0.7f));
  CHECK(ps.predicted[1].head<3>() == Vec3f(0, 0, 0));  // the pin is not written
  CHECK(capAll(false) == 0.0f);  // on the bounds now (within rounding): nothing to do
  // An edge between two pinned particles is left as it is.
  ps.predicted[0][3] = 0.0f;
  ps.predicted[0].head<3>() = Vec3f(-3, 0, 0);
  CHECK(capAll(false) == 0.0f);
  CHECK(length(0) == Approx(3.0f));
  ps.predicted[0][3] = 1.0f;
  // A compliant edge stretches as its material allows, unless the method holds it rigid (pbd).
  es.compliance = {1.0f, 0.0f};
  ps.predicted[0].head<3>() = Vec3f(-3, 0, 0);
  CHECK(capAll(false) == 0.0f);
  CHECK(length(0) == Approx(3.0f));
  CHECK(capAll(true) == Approx(1.7f));
  CHECK(length(0) == Approx(1.3f));
}

TEST_CASE("strain cap: the swing at 1 x 2 holds together with it and stretches sevenfold without", "[physics][strain-cap]") {
  // The stress suite's swing: a sheet hung by two corners swings into a box at the defaults.
  const Metrics off = test::runSceneFile("stress/swing.json", {R"(solver={"strain_cap": 0})"});
  const Metrics on = test::runSceneFile("stress/swing.json", {"solver={}"});
  REQUIRE(off.finite);
  REQUIRE(on.finite);
  CHECK(off.peakEdgeStrain > 3);  // 6.47 measured: edges beside the box reach 7x their length
  CHECK(on.peakEdgeStrain < 1);   // 0.78
  CHECK(off.maxSelfIntersections > 0);
  CHECK(on.maxSelfIntersections == 0);
  CHECK(off.strainCapPasses == 0);
  CHECK(on.strainCapPasses > 0);
  CHECK(on.maxPenetration <= 0.5 * 1e-4);  // the paper's half-thickness at most
  CHECK(on.maxMechanicalEnergyGain <= off.maxMechanicalEnergyGain);
  // At 1/30 s with the suite's 2 x 20 the edges reach 2.8x their length without it.
  const Metrics slow = test::runSceneFile("stress/swing.json", {"solver.dt=0.0333333"});
  CHECK(slow.peakEdgeStrain < 1);  // 0.33
}

TEST_CASE("strain cap: a scene that never reaches it keeps its bits and pays no pass", "[physics][strain-cap]") {
  // Without Chebyshev acceleration the seed peaks at strain 0.29 (with it, the cap acts once).
  const Scene scene = loadScene(test::scenePath("seed_fold.json"), {"solver.chebyshev_rho=0"});
  World plain, capped;
  buildWorld(scene, plain);
  buildWorld(scene, capped);
  REQUIRE(scene.solver.strainCap == 0.3f);  // the default
  SolverSettings settings = scene.solver;
  settings.strainCap = 0.0f;
  REQUIRE(plain.setSolver(settings).ok());
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(plain.step(scene.dt).ok());
    REQUIRE(capped.step(scene.dt).ok());
    REQUIRE(capped.lastStepProfile().strainCapPasses == 0);
  }
  CHECK(plain.stateHash() == capped.stateHash());
  // Below its peak the cap acts, and the fold ends elsewhere.
  World tight;
  buildWorld(scene, tight);
  settings.strainCap = 0.1f;
  REQUIRE(tight.setSolver(settings).ok());
  int64_t passes = 0;
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(tight.step(scene.dt).ok());
    passes += tight.lastStepProfile().strainCapPasses;
  }
  CHECK(passes > 0);
  CHECK(tight.stateHash() != plain.stateHash());
}

TEST_CASE("strain cap: the same bits at 1, 2 and 3 threads", "[physics][strain-cap][determinism]") {
  // Large enough for the sweeps to run in parallel; the cap itself runs in one fixed order.
  const std::vector<std::string> overrides = {"sheet.grid.resolution=[96,96]", "solver={}",
                                              "duration=0.3"};
  const Metrics one = test::runSceneFile("stress/swing.json", overrides, 1);
  CHECK(one.strainCapPasses > 0);
  for (int threads : {2, 3}) {
    INFO(threads << " threads");
    CHECK(test::runSceneFile("stress/swing.json", overrides, threads).stateHash == one.stateHash);
  }
}

TEST_CASE("strain cap: out of range is refused", "[unit][strain-cap]") {
  World world;
  SolverSettings s;
  for (float bad : {-0.1f, 1.0f, std::nanf("")}) {
    s.strainCap = bad;
    CHECK_FALSE(world.setSolver(s).ok());
  }
  s.strainCap = 0.0f;
  CHECK(world.setSolver(s).ok());
}

TEST_CASE("strain cap: passes over the edges at moved particles project what passes over all would", "[physics][strain-cap]") {
  // The drape has a box and no self-collision: the cap acts at the box's corners every substep
  // (33 passes a step), and a pass that visits only the edges the last one moved, and those its
  // own projections reach later in its order, must give the bits of one that visits every edge.
  const Scene scene = loadScene(test::scenePath("drape.json"));
  World active, full;
  buildWorld(scene, active);
  buildWorld(scene, full);
  stateOf(full).strainCapActiveSet = false;
  int64_t passes = 0;
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(active.step(scene.dt).ok());
    REQUIRE(full.step(scene.dt).ok());
    REQUIRE(active.lastStepProfile().strainCapPasses == full.lastStepProfile().strainCapPasses);
    passes += active.lastStepProfile().strainCapPasses;
    INFO("step " << k);
    REQUIRE(active.stateHash() == full.stateHash());
  }
  CHECK(passes > 10 * scene.steps);
}
