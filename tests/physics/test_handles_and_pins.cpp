// Pins hold particles still; handles drive them along keyframes and let go at release.
#include <catch2/catch.hpp>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("handles: a driven corner follows its keyframes and falls freely after release", "[physics][handles]") {
  //   z
  //   ^  3 --- 4 --- 5        a 3x2 sheet; particle 5 (x max, z max) is driven
  //   |  0 --- 1 --- 2
  //   +-----> x
  World world;
  GridDesc g;
  g.sizeX = 0.02f, g.sizeZ = 0.01f, g.resolutionX = 3, g.resolutionZ = 2, g.origin = {0, 1, 0};
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(g), &id).ok());
  HandleDesc h;
  h.sheet = id;
  h.particles = {5};
  h.keys = {{0.0f, {0, 0, 0}}, {0.5f, {0, 0.1f, 0}}};
  h.release = 0.5f;
  REQUIRE(world.addHandle(h, nullptr).ok());
  std::vector<Vec3> x(6);
  for (int k = 0; k < 15; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());  // t = 0.25 s
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(x[5].y == Approx(1.05f).epsilon(1e-5));  // halfway up its keyframes
  CHECK(x[5].x == Approx(0.02f));
  for (int k = 0; k < 45; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());  // t = 1 s, released at 0.5 s
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(x[5].y < 1.0f);  // let go: the whole sheet falls
}

TEST_CASE("pins: pinned particles never move", "[physics][pins]") {
  const Scene scene = loadScene(test::scenePath("hang.json"), {"duration=0.5"});
  World world;
  const SheetId id = test::runToEnd(scene, world);
  std::vector<Vec3> rest(world.particleCount(id)), x(rest.size());
  REQUIRE(world.copyRestPositions(id, rest).ok());
  REQUIRE(world.copyPositions(id, x).ok());
  REQUIRE(scene.pins.size() == 2);
  for (uint32_t p : scene.pins) {
    CHECK(x[p].x == rest[p].x);
    CHECK(x[p].y == rest[p].y);
    CHECK(x[p].z == rest[p].z);
  }
}

TEST_CASE("command line: a run that becomes non-finite exits 3 naming the step and particle", "[physics][cli]") {
  test::TempDir dir;
  std::string err;
  // Gravity of 3e38 m/s^2 overflows float32 in the first step.
  CHECK(test::runCli("run " + test::scenePath("drape.json").string() + " --quiet --out " + dir.path.string() +
                         " --set gravity=[0,-3e38,0]",
                     &err) == 3);
  CHECK_THAT(err, Catch::Matchers::Contains("step 1") && Catch::Matchers::Contains("particle"));
}

TEST_CASE("mesh: a sheet from an OBJ file runs like the same grid", "[physics][mesh]") {
  // Write the 11x11 regular grid of a scene as OBJ, then run both.
  const Scene grid = loadScene(test::scenePath("hang.json"), {"duration=0.5", "sheet.grid.resolution=[11,11]"});
  test::TempDir dir;
  std::string obj;
  for (const Vec3& p : grid.sheet.positions)
    obj += "v " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  for (const auto& t : grid.sheet.triangles)
    obj += "f " + std::to_string(t[0] + 1) + " " + std::to_string(t[1] + 1) + " " + std::to_string(t[2] + 1) + "\n";
  dir.write("sheet.obj", obj);
  const auto file = dir.write("scene.json", R"({"duration": 0.5, "sheet": {"mesh": "sheet.obj"},
      "pins": [{"corner": "top-left"}, {"corner": "top-right"}],
      "solver": {"substeps": 2, "iterations": 20, "damping": 3}})");
  RunOptions options;
  const Metrics fromMesh = runScene(loadScene(file), options);
  const Metrics fromGrid = runScene(grid, options);
  CHECK(fromMesh.particles == 121);
  CHECK(fromMesh.maxDrop == Approx(fromGrid.maxDrop).epsilon(1e-3));
}

TEST_CASE("handles: a grab holds a fallen sheet where it lies, and targets move it from there", "[physics][handles]") {
  // A sheet dropped 30 cm onto a floor. Offsets from the rest position would yank the grabbed
  // corner 30 cm back up in one step; from where it lies, the next step strains nothing.
  const auto grabbed = [](bool fromRest, double* strain) {
    World world;
    SheetId id;
    REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.2f, 11, {0, 0.3f, 0}),
                                           kSystemStretch | kSystemBend | kSystemBoxCollision),
                           &id)
                .ok());
    REQUIRE(world.addBox({{-1, -0.1f, -1}, {1, 0, 1}, 0.5f, {}}, nullptr).ok());
    for (int k = 0; k < 90; ++k) REQUIRE(world.step(1.0f / 60).ok());
    std::vector<Vec3> x(world.particleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    const Vec3 lying = x[0];
    HandleDesc h;
    h.sheet = id;
    h.particles = {0};
    h.offsetsFromRest = fromRest;
    HandleId handle;
    REQUIRE(world.addHandle(h, &handle).ok());
    REQUIRE(world.step(1.0f / 60).ok());
    *strain = world.measure(id).maxEdgeStrain;
    REQUIRE(world.setHandleTarget(handle, {0, 0.05f, 0}, 0.5f).ok());
    for (int k = 0; k < 40; ++k) REQUIRE(world.step(1.0f / 60).ok());
    REQUIRE(world.copyPositions(id, x).ok());
    return std::array<Vec3, 2>{lying, x[0]};
  };
  double strain = 0, yanked = 0;
  const auto [lying, lifted] = grabbed(false, &strain);
  CHECK(lying.y < 1e-3);  // it had landed
  CHECK(strain < 0.01);
  CHECK(lifted.x == Approx(lying.x).margin(1e-6));
  CHECK(lifted.y == Approx(lying.y + 0.05f).margin(1e-6));
  grabbed(true, &yanked);
  CHECK(yanked > 0.1);  // the failure offsets from rest give
}
