// Self-collision: folded layers do not pass through each other, and a scene that does not
// switch it on runs none of it.
#include <catch2/catch.hpp>

#include "test_support.hpp"

using namespace crease;

TEST_CASE("self-collision: a sheet folded flat by handles and pressed never intersects itself", "[physics][collision]") {
  const Metrics m = test::runSceneFile("fold_flat.json");
  REQUIRE(m.finite);
  CHECK(m.maxSelfIntersections == 0);
  CHECK(*m.maxFoldAngleDeg >= 150.0);
  CHECK(*m.foldAngleDeg >= 150.0);  // plastic: it stays folded
}

TEST_CASE("self-collision: off costs nothing (no pass runs), on runs once a substep", "[physics][collision]") {
  auto passes = [](const char* name, std::vector<std::string> overrides) {
    overrides.push_back("duration=0.2");
    const Scene scene = loadScene(test::scenePath(name), overrides);
    World world;
    buildWorld(scene, world);
    StepProfile total;
    for (int64_t k = 0; k < scene.steps; ++k) {
      REQUIRE(world.step(scene.dt).ok());
      const StepProfile p = world.lastStepProfile();
      total.selfCollisionPasses += p.selfCollisionPasses;
      total.boxCollisionPasses += p.boxCollisionPasses;
      total.plasticityPasses += p.plasticityPasses;
      total.selfCollisionMs += p.selfCollisionMs;
      total.plasticityMs += p.plasticityMs;
    }
    return std::make_pair(total, scene.steps * scene.solver.substeps);
  };
  const auto [hang, hangSubsteps] = passes("hang.json", {});
  CHECK(hang.selfCollisionPasses == 0);
  CHECK(hang.boxCollisionPasses == 0);
  CHECK(hang.plasticityPasses == 0);
  const auto [seed, seedSubsteps] = passes("seed_fold.json", {});
  CHECK(seed.selfCollisionPasses == seedSubsteps);
  CHECK(seed.plasticityPasses == seedSubsteps);
  const auto [off, offSubsteps] = passes("seed_fold.json", {R"(sheet.systems=["stretch","bend","box_collision"])"});
  CHECK(off.selfCollisionPasses == 0);
  CHECK(off.plasticityPasses == 0);
  CHECK(off.boxCollisionPasses == offSubsteps);
}
