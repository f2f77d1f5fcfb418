// Coulomb friction against a box: a sheet on a support tilted by an angle stays put while
// tan(angle) < mu and slides when tan(angle) > mu. The support's tilt is gravity's.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

// Tilts gravity by angleDeg (the slope runs along +x), lets the world settle for 10 steps and
// returns the farthest distance (m) a sheet particle from `first` on travels along the slope
// in the next second.
double slideAlongSlope(World& world, SheetId id, double angleDeg, size_t first = 0) {
  const double a = angleDeg * std::numbers::pi / 180;
  REQUIRE(world.setGravity({float(9.81 * std::sin(a)), float(-9.81 * std::cos(a)), 0}).ok());
  SolverSettings solver;
  solver.iterations = 10;
  REQUIRE(world.setSolver(solver).ok());
  std::vector<Vec3> before(world.particleCount(id)), after(before.size());
  for (int k = 0; k < 10; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());  // settle onto the support
  REQUIRE(world.copyPositions(id, before).ok());
  for (int k = 0; k < 60; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  REQUIRE(world.copyPositions(id, after).ok());
  double moved = 0;
  for (size_t i = first; i < after.size(); ++i) moved = std::max(moved, double(after[i].x - before[i].x));
  return moved;
}

// Distance (m) a 5 cm sheet travels along the slope in one second.
double slideDistance(double angleDeg, float mu) {
  World world;
  SheetDesc s = test::gridSheet(test::squareGrid(0.05f, 6, {-0.025f, 0.0f, -0.025f}),
                                kSystemStretch | kSystemBend | kSystemBoxCollision);
  s.material.friction = 0.0f;  // the box's coefficient decides
  SheetId id;
  REQUIRE(world.addSheet(s, &id).ok());
  BoxDesc b;
  b.min = {-1, -0.1f, -1}, b.max = {1, 0, 1}, b.friction = mu;
  REQUIRE(world.addBox(b, nullptr).ok());
  return slideAlongSlope(world, id, angleDeg);
}

}  // namespace

TEST_CASE("friction: a sheet on a tilted support holds below the friction angle and slides above it",
          "[physics][friction]") {
  const float mu = 0.5f;  // friction angle atan(0.5) = 26.6 degrees
  CHECK(slideDistance(20.0, mu) < 1e-4);
  CHECK(slideDistance(25.0, mu) < 1e-4);
  // Above it the sheet accelerates at g (sin a - mu cos a): 0.92 m/s^2 at 30 degrees, so
  // about 0.46 m in a second; at least half of that.
  CHECK(slideDistance(30.0, mu) > 0.5 * 0.5 * 9.81 * (std::sin(0.5236) - mu * std::cos(0.5236)));
  CHECK(slideDistance(45.0, mu) > slideDistance(30.0, mu));
}

namespace {

// Distance (m) the upper of two layers of one sheet travels over the lower, pinned one, in
// one second, with gravity tilted by angleDeg: the layers touch only through self-collision.
double layerSlideDistance(double angleDeg, float mu) {
  // One mesh, two 5 cm squares 0.5 mm apart (t_c = 1 mm): the lower one pinned.
  const GridDesc g = test::squareGrid(0.05f, 6, {-0.025f, 0.0f, -0.025f});
  GridMesh m;
  REQUIRE(makeGrid(g, &m).ok());
  SheetDesc s;
  s.positions = m.positions;
  s.triangles = m.triangles;
  const uint32_t n = uint32_t(m.positions.size());
  for (const Vec3& p : m.positions) s.positions.push_back({p.x, p.y + 0.0005f, p.z});
  for (const auto& t : m.triangles) s.triangles.push_back({t[0] + n, t[1] + n, t[2] + n});
  s.systems = kSystemStretch | kSystemBend | kSystemSelfCollision;
  s.material.friction = mu;
  s.material.collisionThickness = 0.001f;
  World world;
  SheetId id;
  REQUIRE(world.addSheet(s, &id).ok());
  std::vector<uint32_t> lower(n);
  for (uint32_t k = 0; k < n; ++k) lower[k] = k;
  REQUIRE(world.pin(id, lower).ok());
  const double moved = slideAlongSlope(world, id, angleDeg, n);  // the upper layer's particles
  CHECK(world.selfIntersections(id) == 0);
  return moved;
}

}  // namespace

TEST_CASE("friction: a layer resting on a layer of the same sheet holds below the friction angle and slides above it",
          "[physics][friction][self_collision]") {
  // A pin on the lower layer does not tether the upper one: they are separate pieces.
  CHECK(layerSlideDistance(20.0, 0.5f) < 1e-4);  // tan 20 = 0.36 < 0.5
  CHECK(layerSlideDistance(8.0, 0.2f) < 1e-4);   // tan 8 = 0.14 < 0.2
  // Above the friction angle it slides off the 5 cm lower layer within the second.
  CHECK(layerSlideDistance(35.0, 0.5f) > 0.05);  // tan 35 = 0.70 > 0.5
  CHECK(layerSlideDistance(15.0, 0.2f) > 0.05);  // tan 15 = 0.27 > 0.2
}
