// Self-collision: folded layers do not pass through each other, and a scene that does not
// switch it on runs none of it.
#include <catch2/catch.hpp>

#include "systems/self_collision_system.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("self-collision: a sheet folded flat by handles and pressed never intersects itself", "[physics][collision]") {
  const Metrics m = test::runSceneFile("fold_flat.json");
  REQUIRE(m.finite);
  CHECK(m.maxSelfIntersections == 0);
  CHECK(*m.maxFoldAngleDeg >= 150.0);
  CHECK(*m.foldAngleDeg >= 150.0);  // plastic: it stays folded
}

TEST_CASE("self-collision: the seed experiment never intersects itself", "[physics][collision][seed]") {
  // Its handle-held corner used to pass through the layer the carried corner drags past it (2 pairs).
  const Metrics m = test::runSceneFile("seed_fold.json");
  REQUIRE(m.finite);
  CHECK(m.maxSelfIntersections == 0);
}

TEST_CASE("self-collision: the crumple never intersects itself", "[physics][collision][crumple][long]") {
  // Four walls squeeze a 64 x 64 sheet, domed 2 mm, to 40% of its width. At crumple.json's
  // 16 x 48 it arches up in broad folds; flat, 16 x 40 and 12 x 48 let one pair cross, 2 x 10
  // thousands.
  const Metrics m = test::runSceneFile("crumple.json");
  REQUIRE(m.finite);
  CHECK(m.maxSelfIntersections == 0);
  CHECK(m.maxPenetration <= 1e-4);  // the paper's thickness: the walls hold it
  // Domed, it never snaps: kinetic energy peaks at 1.2e-3 J. Flat, it stored the crush in its
  // plane and snapped up at 0.7 s with 8.0e-3 J.
  CHECK(m.maxKineticEnergy < 2.5e-3);
}

TEST_CASE("self-collision: pinned vertices hold up the sheet that falls onto them", "[physics][collision]") {
  // One mesh: a free 3 cm square 1 cm above the apexes of three pinned upright triangles. An
  // apex, not pushed itself, must push the square's triangles; the square's own vertices stay
  // 5 mm from the uprights' planes (t_c 3 mm), so nothing else stops the square.
  SheetDesc s = test::gridSheet(test::squareGrid(0.03f, 4, {0, 0.02f, 0}), kSystemStretch | kSystemBend | kSystemSelfCollision);
  const uint32_t n = uint32_t(s.positions.size());
  std::vector<uint32_t> uprights;
  for (const auto& [x, z] : {std::pair{0.005f, 0.005f}, {0.025f, 0.005f}, {0.015f, 0.025f}}) {
    const uint32_t a = uint32_t(s.positions.size());
    s.positions.push_back({x - 0.004f, 0.0f, z});
    s.positions.push_back({x + 0.004f, 0.0f, z});
    s.positions.push_back({x, 0.01f, z});
    s.triangles.push_back({a, a + 1, a + 2});
    uprights.insert(uprights.end(), {a, a + 1, a + 2});
  }
  s.material.collisionThickness = 0.003f;
  World world;
  SheetId id;
  REQUIRE(world.addSheet(s, &id).ok());
  REQUIRE(world.pin(id, uprights).ok());
  int64_t crossings = 0;
  for (int k = 0; k < 9; ++k) {  // 0.15 s: in free fall the square would be 9 cm below the apexes
    REQUIRE(world.step(1.0f / 60.0f).ok());
    crossings = std::max(crossings, world.selfIntersections(id));
  }
  std::vector<Vec3> x(world.particleCount(id));
  REQUIRE(world.copyPositions(id, x).ok());
  float highest = -1;
  for (uint32_t i = 0; i < n; ++i) highest = std::max(highest, x[i].y);
  CHECK(crossings == 0);
  CHECK(highest > 0.01f);  // resting on the apexes (it slides off them later: a floppy sheet drapes)
}

TEST_CASE("self-collision: edge-edge contacts hold a strip that falls across two others, which vertex-triangle pairs miss",
          "[physics][collision]") {
  // One mesh of 10 cm x 4 mm strips: two along x, 6 cm apart and pinned, and one along z,
  // 1 cm above them and free. No vertex comes near another strip's faces: only long edges
  // meet, so only self_collision_edges can hold the upper strip on the two below.
  auto drop = [](uint32_t systems) {
    SheetDesc s;
    for (const float z : {-0.03f, 0.03f}) {
      const uint32_t a = uint32_t(s.positions.size());
      s.positions.insert(s.positions.end(), {{-0.05f, 0, z - 0.002f}, {0.05f, 0, z - 0.002f}, {0.05f, 0, z + 0.002f},
                                             {-0.05f, 0, z + 0.002f}});
      s.triangles.insert(s.triangles.end(), {{a, a + 1, a + 2}, {a, a + 2, a + 3}});
    }
    s.positions.insert(s.positions.end(), {{-0.002f, 0.01f, -0.05f}, {0.002f, 0.01f, -0.05f}, {0.002f, 0.01f, 0.05f},
                                           {-0.002f, 0.01f, 0.05f}});
    s.triangles.insert(s.triangles.end(), {{8, 9, 10}, {8, 10, 11}});
    s.systems = systems;
    s.material.collisionThickness = 0.001f;
    World world;
    SheetId id;
    REQUIRE(world.addSheet(s, &id).ok());
    const uint32_t lower[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    REQUIRE(world.pin(id, lower).ok());
    int64_t crossings = 0;
    for (int k = 0; k < 30; ++k) {  // 0.5 s: falling freely, the upper strip would end 1.2 m down
      REQUIRE(world.step(1.0f / 60.0f).ok());
      crossings = std::max(crossings, world.selfIntersections(id));
    }
    std::vector<Vec3> x(world.particleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    float lowest = 1;
    for (uint32_t i = 8; i < 12; ++i) lowest = std::min(lowest, x[i].y);
    return std::make_pair(crossings, lowest);
  };
  const uint32_t vertexTriangle = kSystemStretch | kSystemBend | kSystemSelfCollision;
  const auto [crossings, restsAt] = drop(vertexTriangle | kSystemSelfCollisionEdges);
  const auto [unused, fallsTo] = drop(vertexTriangle);
  CHECK(crossings == 0);
  CHECK(restsAt > 0.0f);  // on the lower strips, about t_c above them
  CHECK(restsAt < 0.002f);
  CHECK(fallsTo < -0.5f);  // through them
  (void)unused;
  // The edges need the pairs they add to: refused alone.
  SheetDesc bad = test::gridSheet(test::squareGrid(0.1f, 3), kSystemStretch | kSystemSelfCollisionEdges);
  World world;
  SheetId id;
  CHECK_FALSE(world.addSheet(bad, &id).ok());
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

TEST_CASE("self-collision: layers that start closer than the collision thickness separate slowly", "[physics][collision]") {
  // Two 3 cm squares of one mesh 0.5 mm apart (t_c 4 mm), no gravity: pushed apart at once they
  // would fly off at 3.5 mm / (1/240 s) = 0.84 m/s; they part at kMaxSeparationSpeed at most.
  SheetDesc s = test::gridSheet(test::squareGrid(0.03f, 4, {0, 0, 0}), kSystemStretch | kSystemBend | kSystemSelfCollision);
  const SheetDesc top = test::gridSheet(test::squareGrid(0.03f, 4, {0.002f, 0.0005f, 0.002f}), 0);
  const uint32_t n = uint32_t(s.positions.size());
  s.positions.insert(s.positions.end(), top.positions.begin(), top.positions.end());
  for (auto t : top.triangles) s.triangles.push_back({t[0] + n, t[1] + n, t[2] + n});
  s.material.collisionThickness = 0.004f;
  World world;
  REQUIRE(world.setGravity({0, 0, 0}).ok());
  SheetId id;
  REQUIRE(world.addSheet(s, &id).ok());
  double fastest = 0;
  std::vector<Vec3> x(world.particleCount(id));
  for (int k = 0; k < 24; ++k) {
    REQUIRE(world.step(1.0f / 240.0f).ok());
    fastest = std::max(fastest, world.measure(id).maxSpeed);
  }
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(fastest <= kMaxSeparationSpeed * 1.05);
  CHECK(fastest > 0.01);                      // they do separate
  CHECK(x[n].y - x[0].y > 0.0005f + 0.001f);  // by more than 1 mm in 0.1 s
}
