// Colliders through the API and the scene format: bad input is refused with a message naming
// the field and changes nothing; ids go stale; snapshots carry them.
#include <catch2/catch.hpp>

#include "crease/world.hpp"
#include "test_support.hpp"

using namespace crease;
using Catch::Matchers::Contains;

namespace {

ColliderDesc sphere(Vec3 centre, float radius) {
  ColliderDesc d;
  d.shape = ColliderShape::kSphere;
  d.center = centre;
  d.radius = radius;
  return d;
}

// The SceneError of a scene with these colliders (and files beside it), or "".
std::string sceneError(const std::string& colliders, const std::vector<std::pair<std::string, std::string>>& files = {}) {
  test::TempDir dir;
  for (const auto& [name, body] : files) dir.write(name, body);
  const auto file = dir.write("scene.json", R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]}}, "colliders": )" +
                                                colliders + "}");
  try {
    const Scene scene = loadScene(file);
    World world;
    buildWorld(scene, world);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("collider api: bad descriptions are refused with the field named, and change nothing", "[unit][colliders]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 6, {0, 0.1f, 0})), &id).ok());
  REQUIRE(world.addCollider(sphere({0, 0, 0}, 0.05f), nullptr).ok());
  REQUIRE(world.step(1.0f / 60).ok());
  const uint64_t hash = world.stateHash();
  const size_t size = world.snapshotSize();
  const auto refused = [&](ColliderDesc d, const char* words) {
    ColliderId c{7, 7};
    const Status s = world.addCollider(d, &c);
    INFO(s.message);
    CHECK(s.code == StatusCode::kInvalidArgument);
    CHECK_THAT(s.message, Contains(words));
    CHECK(c.index == 7);  // not written
    CHECK(world.snapshotSize() == size);
    CHECK(world.stateHash() == hash);
  };
  refused(sphere({0, 0, 0}, 0), "sphere radius");
  refused(sphere({0, 0, 0}, -1), "sphere radius");
  refused(sphere({0, NAN, 0}, 0.1f), "sphere center");
  refused(sphere({0, 0, 0}, INFINITY), "sphere radius");
  ColliderDesc capsule;
  capsule.shape = ColliderShape::kCapsule;
  capsule.b = {1, 0, 0};
  refused(capsule, "capsule radius");
  capsule.radius = 0.1f;
  capsule.a = {INFINITY, 0, 0};
  refused(capsule, "capsule a and b");
  ColliderDesc plane;
  plane.shape = ColliderShape::kPlane;
  refused(plane, "plane normal");
  plane.normal = {0, 1, 0};
  plane.point = {0, NAN, 0};
  refused(plane, "plane point");
  ColliderDesc mesh;
  mesh.shape = ColliderShape::kMesh;
  refused(mesh, "needs vertices and triangles");
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 1, 3}};
  refused(mesh, "triangle 0 names vertex 3");
  mesh.triangles = {{0, 2, 1}, {0, 1, 1}};
  refused(mesh, "triangle 1 has no area");
  mesh.triangles = {{0, 2, 1}};
  mesh.vertices[2].z = NAN;
  refused(mesh, "vertex 2 must be finite");
  ColliderDesc odd = sphere({0, 0, 0}, 0.1f);
  odd.shape = ColliderShape(42);
  refused(odd, "shape is not one of");
  ColliderDesc slippery = sphere({0, 0, 0}, 0.1f);
  slippery.friction = -0.1f;
  refused(slippery, "friction");
  ColliderDesc late = sphere({0, 0, 0}, 0.1f);
  late.keys = {{1.0f, {0, 0, 0}}, {0.5f, {0, 1, 0}}};
  refused(late, "key 1 comes before");
}

TEST_CASE("collider api: a removed collider's id is stale, and the others keep theirs", "[unit][colliders]") {
  World world;
  ColliderId a, b;
  REQUIRE(world.addCollider(sphere({0, 0, 0}, 0.1f), &a).ok());
  REQUIRE(world.addCollider(sphere({1, 0, 0}, 0.1f), &b).ok());
  REQUIRE(world.removeCollider(a).ok());
  ColliderContact c;
  CHECK(world.removeCollider(a).code == StatusCode::kStaleId);
  CHECK(world.colliderContact(a, &c).code == StatusCode::kStaleId);
  CHECK(world.setColliderTarget(a, {0, 0, 0}, 1).code == StatusCode::kStaleId);
  CHECK(world.colliderContact(b, &c).ok());
  CHECK(world.setColliderTarget(b, {0, NAN, 0}, 1).code == StatusCode::kInvalidArgument);
  CHECK(world.setColliderTarget(b, {0, 1, 0}, -1).code == StatusCode::kInvalidArgument);
  ColliderId c2;  // takes the freed slot with a new generation
  REQUIRE(world.addCollider(sphere({2, 0, 0}, 0.1f), &c2).ok());
  CHECK(c2.index == a.index);
  CHECK(world.colliderContact(a, &c).code == StatusCode::kStaleId);
}

TEST_CASE("collider api: a snapshot carries a moving collider, and restoring continues bit-identically",
          "[unit][colliders]") {
  const auto build = [](World& world) {
    SheetId id;
    REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.2f, 11, {-0.1f, 0.05f, -0.1f}),
                                           kSystemStretch | kSystemBend | kSystemBoxCollision),
                           &id)
                .ok());
    ColliderDesc capsule;  // rising under the sheet
    capsule.shape = ColliderShape::kCapsule;
    capsule.a = {-0.2f, -0.05f, 0}, capsule.b = {0.2f, -0.05f, 0}, capsule.radius = 0.03f;
    capsule.keys = {{0.0f, {0, 0, 0}}, {1.0f, {0, 0.1f, 0}}};
    REQUIRE(world.addCollider(capsule, nullptr).ok());
  };
  World world;
  build(world);
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60).ok());
  std::vector<std::byte> saved(world.snapshotSize());
  REQUIRE(world.snapshot(saved).ok());
  for (int k = 0; k < 40; ++k) REQUIRE(world.step(1.0f / 60).ok());
  const uint64_t expected = world.stateHash();
  World fresh;
  build(fresh);
  REQUIRE(fresh.restore(saved).ok());
  for (int k = 0; k < 40; ++k) REQUIRE(fresh.step(1.0f / 60).ok());
  CHECK(fresh.stateHash() == expected);
  World sphereWorld;  // the same sheet beside a sphere: as many colliders, not the same
  REQUIRE(sphereWorld.addSheet(test::gridSheet(test::squareGrid(0.2f, 11, {-0.1f, 0.05f, -0.1f}),
                                               kSystemStretch | kSystemBend | kSystemBoxCollision),
                               nullptr)
              .ok());
  REQUIRE(sphereWorld.addCollider(sphere({0, -1, 0}, 0.1f), nullptr).ok());
  CHECK_THAT(sphereWorld.restore(saved).message, Contains("colliders"));
  World other;  // without the collider: a different world
  REQUIRE(other.addSheet(test::gridSheet(test::squareGrid(0.2f, 11, {-0.1f, 0.05f, -0.1f}),
                                         kSystemStretch | kSystemBend | kSystemBoxCollision),
                         nullptr)
              .ok());
  CHECK_THAT(other.restore(saved).message, Contains("colliders"));
}

TEST_CASE("collider scenes: bad colliders name the entry and the field", "[unit][colliders][input]") {
  CHECK(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0], "radius": 0.1}])") == "");
  CHECK_THAT(sceneError(R"([{"center": [0, 0, 0]}])"), Contains("colliders[0]: a collider needs a shape"));
  CHECK_THAT(sceneError(R"([{"shape": "cube"}])"), Contains("colliders[0].shape: unknown shape 'cube'"));
  CHECK_THAT(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0]}])"), Contains("colliders[0]: a sphere needs radius"));
  CHECK_THAT(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0], "radius": -1}])"),
             Contains("colliders[0].radius: must be positive"));
  CHECK_THAT(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0], "radius": 1, "normal": [0, 1, 0]}])"),
             Contains("colliders[0].normal: is not a field of a sphere"));
  CHECK_THAT(sceneError(R"([{"shape": "capsule", "a": [0, 0, 0], "radius": 1}])"), Contains("a capsule needs b"));
  CHECK_THAT(sceneError(R"([{"shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}])"),
             Contains("colliders[0].normal: must not be zero"));
  CHECK_THAT(sceneError(R"([{"shape": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "offset": [0, 1, 0]}])"),
             Contains("colliders[0].offset: is not a field of a plane"));
  CHECK_THAT(sceneError(R"([{"shape": "mesh", "obj": "none.obj"}])"), Contains("none.obj"));
  CHECK_THAT(sceneError(R"([{"shape": "mesh", "obj": "empty.obj"}])", {{"empty.obj", "# nothing\n"}}), Contains("empty.obj"));
  CHECK_THAT(sceneError(R"([{"shape": "mesh", "obj": "flat.obj"}])", {{"flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"}}),
             Contains("colliders[0]: mesh collider triangle 0 has no area"));
  CHECK_THAT(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0], "radius": 1,
                             "keys": [{"t": 1, "offset": [0, 0, 0]}, {"t": 0.5, "offset": [0, 0, 0]}]}])"),
             Contains("colliders[0].keys[1].t: keys must be in time order"));
  CHECK_THAT(sceneError(R"([{"shape": "sphere", "center": [0, 0, 0], "radius": 1, "friction": -1}])"),
             Contains("colliders[0].friction: must be non-negative"));
}

TEST_CASE("collider scenes: a mesh's offset moves it, and `systems` without box_collision warns", "[unit][colliders][input]") {
  test::TempDir dir;
  dir.write("tri.obj", "v 0 0 0\nv 0 0 1\nv 1 0 0\nf 1 2 3\n");
  const auto file = dir.write("scene.json", R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]},
      "systems": ["stretch", "bend"]},
      "colliders": [{"shape": "mesh", "obj": "tri.obj", "offset": [0, -0.5, 0]}]})");
  const Scene scene = loadScene(file);
  REQUIRE(scene.colliders.size() == 1);
  CHECK(scene.colliders[0].vertices[1].y == -0.5f);
  REQUIRE(scene.warnings.size() == 1);
  CHECK_THAT(scene.warnings[0], Contains("sheet.systems: warning: leaves out box_collision"));
  for (const std::string& command : {"validate " + file.string(),
                                    "run --quiet --set duration=0.02 --out " + (dir.path / "out").string() + " " + file.string()}) {
    std::string err;
    CHECK(test::runCli(command, &err) == 0);
    CHECK_THAT(err, Contains("warning:"));
  }
  // Without `systems` the sheet collides with what the scene has, and nothing warns.
  const auto quiet = dir.write("quiet.json", R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]}},
      "colliders": [{"shape": "sphere", "center": [0, 0, 0], "radius": 0.1}]})");
  const Scene implicit = loadScene(quiet);
  CHECK(implicit.warnings.empty());
  CHECK((implicit.sheet.systems & kSystemBoxCollision) != 0);
}
