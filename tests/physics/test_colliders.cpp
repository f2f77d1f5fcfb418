// Colliders: spheres, capsules, planes and one-sided meshes hold paper out, at any speed, with
// friction, and tell the host what they pushed.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

constexpr double kHalfThickness = 0.5e-4;  // paper80's

// A small square sheet of paper (no bending beyond the default), flat at height y.
SheetDesc paperSquare(float size, int n, float y, uint32_t systems = kSystemStretch | kSystemBend | kSystemBoxCollision) {
  SheetDesc s = test::gridSheet(test::squareGrid(size, n, {-size / 2, y, -size / 2}), systems);
  return s;
}

double distance(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y, a.z - b.z); }

}  // namespace

TEST_CASE("colliders: paper draped over a sphere, a capsule and a mesh bowl stays outside, uncrossed",
          "[physics][colliders]") {
  for (const char* name : {"colliders/sphere.json", "colliders/capsule.json", "colliders/bowl.json"}) {
    INFO(name);
    const Metrics m = test::runSceneFile(name);
    REQUIRE(m.finite);
    CHECK(m.maxPenetration <= kHalfThickness);  // after every step
    CHECK(m.maxSelfIntersections == 0);
    CHECK(m.maxSpeed < 0.05);  // it came to rest on the collider
    // The control: without box_collision the sheet falls into (and through) them.
    const Metrics off = test::runSceneFile(name, {R"(sheet.systems=["stretch","bend"])"});
    CHECK(off.maxPenetration > 0.01);
  }
}

TEST_CASE("colliders: the sheet rests on the sphere's top and in the bowl's bottom", "[physics][colliders]") {
  const auto lowest = [](const char* name, const char* what) {
    const Scene scene = loadScene(test::scenePath(name));
    World world;
    const SheetId id = test::runToEnd(scene, world);
    std::vector<Vec3> x(world.particleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    double low = INFINITY, high = -INFINITY, centre = 0;
    for (const Vec3& p : x) low = std::min(low, double(p.y)), high = std::max(high, double(p.y));
    centre = x[x.size() / 2].y;  // the grid's middle particle
    INFO(what);
    return std::array<double, 3>{low, high, centre};
  };
  // Sphere of radius 0.08 at the origin: the middle lies on its top, the edges hang below it.
  const auto sphere = lowest("colliders/sphere.json", "sphere");
  CHECK(sphere[2] == Approx(0.08 + kHalfThickness).margin(2e-3));
  CHECK(sphere[0] < 0.0);
  // The bowl's bottom is at y = 0: the middle lies there, the corners climb its sides.
  const auto bowl = lowest("colliders/bowl.json", "bowl");
  CHECK(bowl[2] == Approx(0.0).margin(3e-3));  // the bowl's chords lie up to 1.5 mm inside the sphere
  CHECK(bowl[0] > -1e-3);
  CHECK(bowl[1] > 0.03);
}

TEST_CASE("colliders: a sphere at 20 m/s pushes a hanging sheet instead of passing through it",
          "[physics][colliders]") {
  // The scene's sphere (radius 3 cm) crosses the sheet's plane, z = 0.2, at 20 m/s: 17 cm a
  // substep, and no substep ends with it within 2 cm of the sheet. Only the test of each
  // particle's motion relative to it over the substep can see the sheet.
  const Scene scene = loadScene(test::scenePath("colliders/fast_sphere.json"));
  World world;
  const SheetId id = buildWorld(scene, world);
  std::vector<Vec3> x(world.particleCount(id));
  double farthest = 0, deepest = 0;
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(world.step(scene.dt).ok());
    deepest = std::max(deepest, world.measure(id).penetration);
    REQUIRE(world.copyPositions(id, x).ok());
    for (const Vec3& p : x) farthest = std::max(farthest, double(p.z));
  }
  CHECK(deepest <= kHalfThickness);
  CHECK(farthest > 0.3);  // carried at least 10 cm on
}

TEST_CASE("colliders: a sheet resting on a plane gets its weight back as the plane's impulse", "[physics][colliders]") {
  World world;
  SheetDesc sheet = paperSquare(0.1f, 11, 0.001f);
  SheetId id;
  REQUIRE(world.addSheet(sheet, &id).ok());
  ColliderDesc plane;
  plane.shape = ColliderShape::kPlane;
  plane.point = {0, 0, 0};
  plane.normal = {0, 2, 0};  // normalized by the world
  ColliderId floor;
  REQUIRE(world.addCollider(plane, &floor).ok());
  const float dt = 1.0f / 60;
  for (int k = 0; k < 60; ++k) REQUIRE(world.step(dt).ok());
  ColliderContact c;
  REQUIRE(world.colliderContact(floor, &c).ok());
  const double weight = 0.080 * 0.1 * 0.1 * 9.81;  // N
  CHECK(c.impulse.y == Approx(weight * dt).epsilon(0.01));
  CHECK(std::abs(c.impulse.x) < 1e-3 * weight * dt);
  CHECK(c.particles == 121);
  // Lying on it, a vertex at the half-thickness above it.
  std::vector<Vec3> x(121);
  REQUIRE(world.copyPositions(id, x).ok());
  for (const Vec3& p : x) CHECK(p.y == Approx(kHalfThickness).margin(1e-6));
}

TEST_CASE("colliders: on a slope the plane's friction holds paper below its angle and lets it slide above",
          "[physics][colliders][friction]") {
  // Coulomb: a sheet on a plane tilted by theta sticks when tan(theta) < mu. The contact
  // takes the larger of the two coefficients, so the sheet's own is 0 here.
  const auto slide = [](double degrees) {
    World world;
    SheetDesc sheet = paperSquare(0.1f, 11, 0.0f);
    sheet.material.friction = 0;
    const double theta = degrees * std::numbers::pi / 180;
    // Tilt the sheet onto the plane (about z): x -> (x cos, x sin).
    for (Vec3& p : sheet.positions) p = {float(p.x * std::cos(theta)), float(p.x * std::sin(theta) + 1e-4), p.z};
    SheetId id;
    REQUIRE(world.addSheet(sheet, &id).ok());
    ColliderDesc plane;
    plane.shape = ColliderShape::kPlane;
    plane.normal = {float(-std::sin(theta)), float(std::cos(theta)), 0};
    plane.friction = 0.5f;
    REQUIRE(world.addCollider(plane, nullptr).ok());
    std::vector<Vec3> before(world.particleCount(id)), after(before.size());
    REQUIRE(world.copyPositions(id, before).ok());
    for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60).ok());
    REQUIRE(world.copyPositions(id, after).ok());
    return distance(before[60], after[60]);
  };
  CHECK(slide(20) < 1e-3);  // tan 20 = 0.36 < 0.5
  // tan 35 = 0.70: a = g (sin - mu cos) = 1.61 m/s^2, 0.20 m in half a second.
  CHECK(slide(35) == Approx(0.5 * 9.81 * (std::sin(35 * std::numbers::pi / 180) - 0.5 * std::cos(35 * std::numbers::pi / 180)) * 0.25).epsilon(0.1));
}

TEST_CASE("colliders: a closed mesh of a sphere holds paper as the sphere does", "[physics][colliders]") {
  // A UV sphere of 0.08 m (its triangles facing out) in place of colliders/sphere.json's
  // sphere: the sheet's middle rests on it, and no vertex is inside its chords.
  const int rings = 16, segments = 32;
  const float r = 0.08f;
  ColliderDesc mesh;
  mesh.shape = ColliderShape::kMesh;
  mesh.vertices.push_back({0, r, 0});
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = std::numbers::pi * i / rings, ph = 2 * std::numbers::pi * j / segments;
      mesh.vertices.push_back({float(r * std::sin(th) * std::cos(ph)), float(r * std::cos(th)), float(r * std::sin(th) * std::sin(ph))});
    }
  mesh.vertices.push_back({0, -r, 0});
  const auto at = [&](int i, int j) { return uint32_t(1 + (i - 1) * segments + (j % segments)); };
  const uint32_t bottom = uint32_t(mesh.vertices.size() - 1);
  for (int j = 0; j < segments; ++j) {
    mesh.triangles.push_back({0, at(1, j + 1), at(1, j)});
    mesh.triangles.push_back({bottom, at(rings - 1, j), at(rings - 1, j + 1)});
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      mesh.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  int outward = 0;
  for (const auto& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const double nx = (b.y - a.y) * (c.z - a.z) - (b.z - a.z) * (c.y - a.y);
    const double ny = (b.z - a.z) * (c.x - a.x) - (b.x - a.x) * (c.z - a.z);
    const double nz = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    outward += nx * (a.x + b.x + c.x) + ny * (a.y + b.y + c.y) + nz * (a.z + b.z + c.z) > 0;
  }
  REQUIRE(outward == int(mesh.triangles.size()));
  World world;
  SheetId id;
  REQUIRE(world.addSheet(paperSquare(0.3f, 31, 0.1f), &id).ok());
  REQUIRE(world.addCollider(mesh, nullptr).ok());
  ColliderDesc floor;  // as in colliders/sphere.json: balanced on the top alone, the sheet slides off
  floor.shape = ColliderShape::kPlane;
  floor.point = {0, -r, 0};
  floor.normal = {0, 1, 0};
  REQUIRE(world.addCollider(floor, nullptr).ok());
  for (int k = 0; k < 90; ++k) REQUIRE(world.step(1.0f / 60).ok());
  const SheetMeasures m = world.measure(id);
  std::vector<Vec3> x(world.particleCount(id));
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(distance(x[x.size() / 2], {0, 0, 0}) < r + 1e-3);  // the middle lies on it
  // No vertex inside the sphere the chords enclose.
  const double inner = r * std::cos(std::numbers::pi / rings) * std::cos(std::numbers::pi / segments);
  for (const Vec3& p : x) CHECK(distance(p, {0, 0, 0}) > inner - kHalfThickness);
  CHECK(m.penetration <= kHalfThickness);
}

TEST_CASE("colliders: a keyframed collider moves by its offsets, and setColliderTarget steers it", "[physics][colliders]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(paperSquare(0.1f, 11, 0.02f), &id).ok());
  ColliderDesc lift;  // a plane under the sheet, rising 5 cm over its first second
  lift.shape = ColliderShape::kPlane;
  lift.normal = {0, 1, 0};
  lift.keys = {{0.0f, {0, 0, 0}}, {1.0f, {0, 0.05f, 0}}};
  ColliderId c;
  REQUIRE(world.addCollider(lift, &c).ok());
  for (int k = 0; k < 90; ++k) REQUIRE(world.step(1.0f / 60).ok());
  std::vector<Vec3> x(world.particleCount(id));
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(x[60].y == Approx(0.05 + kHalfThickness).margin(1e-4));
  REQUIRE(world.setColliderTarget(c, {0, 0.1f, 0}, 0.5f).ok());  // from where it was added
  for (int k = 0; k < 60; ++k) REQUIRE(world.step(1.0f / 60).ok());
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(x[60].y == Approx(0.1 + kHalfThickness).margin(1e-4));
}

TEST_CASE("colliders: past an open mesh's rim is outside, whatever side of its last triangle", "[physics][colliders]") {
  // A 20 cm square floor of two triangles facing up. A scrap of paper 2 mm below its plane and
  // 1 mm beyond its edge is beside the rim, not inside it: it falls, not pushed 2 mm up.
  ColliderDesc floor;
  floor.shape = ColliderShape::kMesh;
  floor.vertices = {{-0.1f, 0, -0.1f}, {0.1f, 0, -0.1f}, {0.1f, 0, 0.1f}, {-0.1f, 0, 0.1f}};
  floor.triangles = {{0, 2, 1}, {0, 3, 2}};
  World world;
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.01f, 3, {0.101f, -0.002f, 0}),
                                         kSystemStretch | kSystemBend | kSystemBoxCollision),
                         &id)
              .ok());
  REQUIRE(world.addCollider(floor, nullptr).ok());
  REQUIRE(world.step(1.0f / 60).ok());
  std::vector<Vec3> x(world.particleCount(id));
  REQUIRE(world.copyPositions(id, x).ok());
  for (const Vec3& p : x) CHECK(p.y < -0.002f);
  CHECK(world.measure(id).penetration == 0.0);  // and it is not counted as inside
}
