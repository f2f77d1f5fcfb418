// Whole-scene physics: a hanging sheet settles; boxes hold paper out.
#include <catch2/catch.hpp>
#include <cmath>

#include "crease/world.hpp"
#include "crease/grid.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("hang: a sheet pinned at two corners settles, inextensible and at rest", "[physics][hang]") {
  // At 4 s to 4.5 s it still sways at about 1 mm/s, with or without Chebyshev acceleration
  // (0.96 and 1.33 mm/s at 4 s, 1.10 and 1.13 at 4.5 s); at 5 s both are under half that.
  const Metrics m = test::runSceneFile("hang.json", {"duration=5"});
  REQUIRE(m.finite);
  CHECK(m.iterations == 20);
  CHECK(m.maxEdgeStrain < 1e-3);
  CHECK(m.maxSpeed < 1e-3);                 // m/s: settled
  CHECK(m.maxDrop == Approx(0.2).epsilon(0.02));  // hangs its own height below the pins
}

TEST_CASE("hang: without long-range attachments the sheet stretches (the failure they fix)", "[physics][hang]") {
  // A small compliance switches the tethers off; the stretch is then orders of magnitude larger.
  const Metrics tethered = test::runSceneFile("hang.json", {"duration=1"});
  const Metrics plain = test::runSceneFile("hang.json", {"duration=1", "sheet.material.stretch_compliance=1e-12"});
  REQUIRE(plain.finite);
  CHECK(plain.maxEdgeStrain > 10 * tethered.maxEdgeStrain);
}

TEST_CASE("hang: an L's arm hangs from its inner corner, stretched little and gaining no energy", "[physics][hang]") {
  // The stress suite's L, pinned along the top of its upright: the arm's tie to the pin runs
  // round the inner corner, slack until the arm has swung far round it, so the arm's top edge
  // once ended 11% stretched. Ties to the corner hold it; they move both ends, so no method
  // gains mechanical energy (moving only the arm's end did: 5e-4 J under serial-gs).
  for (const char* method : {"colored-gs", "serial-gs"}) {
    INFO(method);
    const Scene scene = loadScene(test::scenePath("stress/lshape.json"), {std::string("solver.method=") + method});
    World world;
    const SheetId id = test::runToEnd(scene, world);
    std::vector<Vec3> x(world.particleCount(id)), rest(x.size());
    std::vector<std::array<uint32_t, 3>> triangles(world.triangleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    REQUIRE(world.copyRestPositions(id, rest).ok());
    REQUIRE(world.copyTriangles(id, triangles).ok());
    const auto distance = [](Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y, a.z - b.z); };
    double stretch = 0;  // the most any edge is longer than at rest
    for (const auto& t : triangles)
      for (int k = 0; k < 3; ++k)
        stretch = std::max(stretch, distance(x[t[k]], x[t[(k + 1) % 3]]) / distance(rest[t[k]], rest[t[(k + 1) % 3]]) - 1.0);
    CHECK(stretch < 0.05);
    const Metrics m = test::runSceneFile("stress/lshape.json", {std::string("solver.method=") + method});
    CHECK(m.maxMechanicalEnergyGain == 0.0);  // kinetic plus potential never above the start
  }
}

TEST_CASE("hang: with Chebyshev acceleration the L's arm ends under 5% strained at 2 x 20", "[physics][hang][solver]") {
  // Without it the lower edge below the arm's root ends 7.6% compressed: the iterations do not
  // carry the arm's weight round to the upright's pins. The default's rho 0.7 leaves 4.2%.
  const Metrics plain = test::runSceneFile("stress/lshape.json", {"solver.chebyshev_rho=0"});
  const Metrics accelerated = test::runSceneFile("stress/lshape.json");
  CHECK(plain.maxEdgeStrain > 0.05);
  CHECK(accelerated.maxEdgeStrain < 0.05);
  CHECK(accelerated.peakEdgeStrain < plain.peakEdgeStrain);
  CHECK(accelerated.maxMechanicalEnergyGain == 0.0);
}

namespace {

struct DropOnBox {
  World world;
  SheetId sheet;
  Vec3 boxMin{-0.2f, -0.1f, -0.2f}, boxMax{0.2f, 0.0f, 0.2f};

  explicit DropOnBox(float friction = 0.5f, GridPattern pattern = GridPattern::kRegular) {
    GridDesc g = test::squareGrid(0.1f, 11, {-0.05f, 0.05f, -0.05f});
    g.pattern = pattern;
    REQUIRE(world.addSheet(test::gridSheet(g, kSystemStretch | kSystemBend | kSystemBoxCollision), &sheet).ok());
    BoxDesc b;
    b.min = boxMin, b.max = boxMax, b.friction = friction;
    REQUIRE(world.addBox(b, nullptr).ok());
    SolverSettings solver;
    solver.iterations = 10;
    solver.damping = 1.0f;
    REQUIRE(world.setSolver(solver).ok());
  }
  bool anyInside() const {
    std::vector<Vec3> x(world.particleCount(sheet));
    REQUIRE(world.copyPositions(sheet, x).ok());
    for (const Vec3& p : x)
      if (p.x > boxMin.x && p.x < boxMax.x && p.y > boxMin.y && p.y < boxMax.y && p.z > boxMin.z && p.z < boxMax.z)
        return true;
    return false;
  }
};

}  // namespace

TEST_CASE("box: a sheet dropped on a box never ends a step inside it and comes to rest on its top face",
          "[physics][box]") {
  DropOnBox scene;
  for (int k = 0; k < 120; ++k) {
    REQUIRE(scene.world.step(1.0f / 60.0f).ok());
    REQUIRE_FALSE(scene.anyInside());
  }
  std::vector<Vec3> x(scene.world.particleCount(scene.sheet));
  REQUIRE(scene.world.copyPositions(scene.sheet, x).ok());
  for (const Vec3& p : x) CHECK(p.y == Approx(0.5e-4).margin(1e-5));  // top face + half the thickness
  CHECK(scene.world.measure(scene.sheet).maxSpeed < 1e-3);
}

TEST_CASE("box: sheets of one world rest on a box each at its own half-thickness, and one without box collision falls through",
          "[physics][box]") {
  // Three 10 cm sheets side by side over one box: the substep's last box pass must give each
  // sheet its own radius and skip the sheet that has no box collision.
  World world;
  const auto sheet = [&](float x, float thickness, uint32_t systems) {
    SheetDesc s = test::gridSheet(test::squareGrid(0.1f, 11, {x, 0.05f, -0.05f}), systems);
    s.material.thickness = thickness;
    SheetId id;
    REQUIRE(world.addSheet(s, &id).ok());
    return id;
  };
  const SheetId thin = sheet(-0.35f, 1e-4f, kSystemStretch | kSystemBend | kSystemBoxCollision);
  const SheetId thick = sheet(-0.05f, 4e-4f, kSystemStretch | kSystemBend | kSystemBoxCollision);
  const SheetId ghost = sheet(0.25f, 1e-4f, kSystemStretch | kSystemBend);
  BoxDesc b;
  b.min = {-0.5f, -0.1f, -0.2f}, b.max = {0.5f, 0.0f, 0.2f}, b.friction = 0.5f;
  REQUIRE(world.addBox(b, nullptr).ok());
  SolverSettings solver;
  solver.iterations = 10;
  solver.damping = 1.0f;
  REQUIRE(world.setSolver(solver).ok());
  for (int k = 0; k < 120; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  const auto heights = [&](SheetId id) {
    std::vector<Vec3> x(world.particleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    std::vector<float> y;
    for (const Vec3& p : x) y.push_back(p.y);
    return y;
  };
  for (float y : heights(thin)) CHECK(y == Approx(0.5e-4).margin(1e-5));
  for (float y : heights(thick)) CHECK(y == Approx(2e-4).margin(1e-5));
  for (float y : heights(ghost)) CHECK(y < -1.0f);  // 2 s of free fall from 5 cm: about -19 m
}

TEST_CASE("box: a sheet falling onto a kinematic box lid moving up is pushed, never passed", "[physics][box]") {
  World world;
  const SheetDesc s = test::gridSheet(test::squareGrid(0.1f, 6, {-0.05f, 0.1f, -0.05f}),
                                      kSystemStretch | kSystemBend | kSystemBoxCollision);
  SheetId id;
  REQUIRE(world.addSheet(s, &id).ok());
  // A 1 cm thick box sweeping upward 30 cm in one 1/60 s step.
  BoxDesc b;
  b.min = {-0.2f, -0.01f, -0.2f}, b.max = {0.2f, 0.0f, 0.2f};
  b.keys = {{0.0f, {0, 0, 0}}, {1.0f / 60.0f, {0, 0.3f, 0}}};
  REQUIRE(world.addBox(b, nullptr).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<Vec3> x(s.positions.size());
  REQUIRE(world.copyPositions(id, x).ok());
  for (const Vec3& p : x) CHECK(p.y >= 0.3f);  // carried on the box's top face, not left below it
}

TEST_CASE("fast_box: a thin box swept through a hanging sheet at 20 and 50 m/s pushes it and never passes through",
          "[physics][box]") {
  // 0.2 m in 0.01 s, and the stress suite's 0.5 m in 0.01 s (most of it inside one substep),
  // both stopping 1 cm past the sheet's plane.
  const std::string name = GENERATE(std::string("fast_box.json"), std::string("stress/fast_box_50.json"));
  INFO(name);
  const Scene scene = loadScene(test::scenePath(name));
  World world;
  const SheetId id = buildWorld(scene, world);
  REQUIRE(scene.boxes.size() == 1);
  const BoxDesc& box = scene.boxes[0];
  const float sweep = box.keys.back().offset.z;
  std::vector<Vec3> x(world.particleCount(id));
  bool swept = false;
  int64_t inPath = 0;  // particle checks in the box's footprint after the sweep
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(world.step(scene.dt).ok());
    if (world.time() < box.keys.back().time) continue;
    swept = true;
    REQUIRE(world.copyPositions(id, x).ok());
    for (const Vec3& p : x) {
      const bool inFootprint = p.x > box.min.x && p.x < box.max.x && p.y > box.min.y && p.y < box.max.y;
      if (!inFootprint) continue;
      ++inPath;
      // Behind the box's final back face means it went through; inside means it is stuck in it.
      CHECK(p.z >= box.max.z + sweep);
    }
  }
  CHECK(swept);
  CHECK(inPath > 0);
  CHECK(world.measure(id).maxEdgeStrain < 0.02);
}
