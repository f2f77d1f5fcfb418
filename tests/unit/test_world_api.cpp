// The World's API across several sheets and late changes: cases a review found.
#include <catch2/catch.hpp>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

SheetDesc gridSheet(int n, Vec3 origin, uint32_t systems) {
  GridDesc g;
  g.sizeX = g.sizeZ = 0.1f, g.resolutionX = g.resolutionZ = n, g.origin = origin;
  GridMesh m;
  REQUIRE(makeGrid(g, &m).ok());
  SheetDesc s;
  s.positions = m.positions;
  s.triangles = m.triangles;
  s.systems = systems;
  return s;
}

}  // namespace

TEST_CASE("world: an elastic sheet beside a plastic sheet without bending steps safely", "[unit][world]") {
  for (bool plasticFirst : {false, true}) {
    World world;
    const SheetDesc elastic = gridSheet(6, {0, 0, 0}, kSystemStretch | kSystemBend);
    const SheetDesc plastic = gridSheet(6, {1, 0, 0}, kSystemStretch | kSystemPlasticity | kSystemDamage);
    SheetId a, b;
    REQUIRE(world.addSheet(plasticFirst ? plastic : elastic, &a).ok());
    REQUIRE(world.addSheet(plasticFirst ? elastic : plastic, &b).ok());
    for (int k = 0; k < 10; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
    CHECK(world.measure(a).finite);
    CHECK(world.measure(b).finite);
  }
}

TEST_CASE("world: a handle added after the first step follows its keys exactly", "[unit][world]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(gridSheet(6, {0, 1, 0}, kSystemStretch | kSystemBend), &id).ok());
  const uint32_t corner = 0;
  REQUIRE(world.pin(id, std::span<const uint32_t>(&corner, 1)).ok());  // tethers tie every particle to it
  REQUIRE(world.step(1.0f / 60.0f).ok());
  HandleDesc h;
  h.sheet = id;
  h.particles = {35};  // the far corner
  h.keys = {{0.0f, {0, 0, 0}}, {10.0f, {0, 0, 0}}};  // held at its rest position
  REQUIRE(world.addHandle(h, nullptr).ok());
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<Vec3> x(36), rest(36);
  world.copyPositions(id, x);
  world.copyRestPositions(id, rest);
  CHECK(x[35].x == rest[35].x);
  CHECK(x[35].y == rest[35].y);
  CHECK(x[35].z == rest[35].z);
}

TEST_CASE("world: bad arguments leave the world unchanged", "[unit][world]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(gridSheet(5, {0, 0, 0}, kSystemStretch | kSystemBend), &id).ok());
  const uint64_t before = world.stateHash();
  const WorldInfo info = world.info();
  const uint32_t outOfRange[2] = {3, 99};
  CHECK(world.pin(id, outOfRange).code == StatusCode::kInvalidArgument);
  CHECK(world.pin(SheetId{7, 0}, outOfRange).code == StatusCode::kStaleId);
  HandleDesc h;
  h.sheet = id;
  h.particles = {1, 1};
  CHECK_FALSE(world.addHandle(h, nullptr).ok());
  BoxDesc b;
  b.min = {1, 1, 1}, b.max = {0, 0, 0};
  CHECK_FALSE(world.addBox(b, nullptr).ok());
  SheetDesc broken = gridSheet(5, {0, 0, 0}, kSystemStretch);
  broken.triangles.push_back({0, 1, 99});
  CHECK(world.addSheet(broken, nullptr).code == StatusCode::kInvalidMesh);
  CHECK_FALSE(world.step(-1.0f).ok());
  CHECK(world.stateHash() == before);
  CHECK(world.info().particles == info.particles);
  CHECK(world.info().edges == info.edges);
  CHECK(world.state().particles.inverseMass(3) > 0);  // the half-valid pin list pinned nothing
}
