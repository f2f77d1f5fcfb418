// Generated sheets (DESIGN 3.3 grid patterns).
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "crease/grid.hpp"
#include "ecs/vec.hpp"

using namespace crease;

namespace {
Vec3f at(const GridMesh& m, uint32_t i) { return {m.positions[i].x, m.positions[i].y, m.positions[i].z}; }
}

TEST_CASE("grid: every pattern tiles the rectangle with upward triangles", "[unit][grid]") {
  for (GridPattern pattern : {GridPattern::kRegular, GridPattern::kAlternating, GridPattern::kEquilateral}) {
    GridDesc d;
    d.sizeX = 0.3f, d.sizeZ = 0.2f, d.resolutionX = 7, d.resolutionZ = 5, d.pattern = pattern;
    d.origin = {1, 2, 3};
    GridMesh m;
    REQUIRE(makeGrid(d, &m).ok());
    CHECK(m.positions.size() == gridParticleCount(d));
    double area = 0;
    for (const auto& t : m.triangles) {
      const Vec3f n = (at(m, t[1]) - at(m, t[0])).cross(at(m, t[2]) - at(m, t[0]));
      CHECK(n.y() > 0);  // wound with normals along +y
      area += 0.5 * n.norm();
    }
    CHECK(area == Approx(0.3 * 0.2).epsilon(1e-5));
    for (const Vec3& p : m.positions) {
      CHECK(p.y == 2.0f);
      CHECK(p.x >= 1.0f - 1e-6f);
      CHECK(p.x <= 1.3f + 1e-6f);
    }
  }
}

TEST_CASE("grid: regular diagonals run from (x min, z min) to (x max, z max)", "[unit][grid]") {
  GridDesc d;
  d.resolutionX = 2, d.resolutionZ = 2;
  GridMesh m;
  REQUIRE(makeGrid(d, &m).ok());
  REQUIRE(m.triangles.size() == 2);
  // Both triangles contain particle 0 (x min, z min) and particle 3 (x max, z max).
  for (const auto& t : m.triangles) {
    const std::set<uint32_t> s(t.begin(), t.end());
    CHECK(s.count(0));
    CHECK(s.count(3));
  }
}

TEST_CASE("grid: equilateral rows keep their ends on the sheet's edges", "[unit][grid]") {
  GridDesc d;
  d.sizeX = 0.2f, d.sizeZ = 0.2f * std::sqrt(3.0f) / 2.0f, d.resolutionX = 11, d.resolutionZ = 11;
  d.pattern = GridPattern::kEquilateral;
  GridMesh m;
  REQUIRE(makeGrid(d, &m).ok());
  for (size_t row = 0; row + 1 < m.rowStart.size(); ++row) {
    CHECK(m.positions[m.rowStart[row]].x == 0.0f);
    CHECK(m.positions[m.rowStart[row + 1] - 1].x == Approx(0.2f));
    CHECK(m.rowStart[row + 1] - m.rowStart[row] == (row % 2 ? 12u : 11u));
  }
}

TEST_CASE("grid: a dome raises the middle and leaves the edges on the plane", "[unit][grid]") {
  for (GridPattern pattern : {GridPattern::kRegular, GridPattern::kAlternating, GridPattern::kEquilateral}) {
    GridDesc d;
    d.sizeX = 0.4f, d.sizeZ = 0.2f, d.resolutionX = 9, d.resolutionZ = 5, d.pattern = pattern;
    d.origin = {-0.2f, 0.5f, 0.0f};
    GridMesh flat, domed;
    REQUIRE(makeGrid(d, &flat).ok());
    d.dome = 0.01f;
    REQUIRE(makeGrid(d, &domed).ok());
    REQUIRE(domed.positions.size() == flat.positions.size());
    CHECK(domed.triangles == flat.triangles);
    double highest = 0;
    for (size_t i = 0; i < flat.positions.size(); ++i) {
      const Vec3 f = flat.positions[i], p = domed.positions[i];
      CHECK(p.x == f.x);
      CHECK(p.z == f.z);
      const double u = (f.x + 0.2) / 0.4 - 0.5, w = f.z / 0.2 - 0.5;
      CHECK(p.y - 0.5 == Approx(0.01 * std::cos(M_PI * u) * std::cos(M_PI * w)).margin(1e-7));
      CHECK(p.y >= 0.5f - 1e-7f);  // nothing below the plane
      if (f.x == -0.2f || f.x == 0.2f || f.z == 0.0f || f.z == 0.2f) CHECK(p.y == 0.5f);  // the edges on it
      highest = std::max(highest, double(p.y) - 0.5);
    }
    CHECK(highest == Approx(0.01).margin(1e-6));  // the middle particle (odd resolutions)
  }
}

TEST_CASE("grid: bad sizes and resolutions are refused", "[unit][grid]") {
  GridMesh m;
  GridDesc d;
  d.resolutionX = 1;
  CHECK_FALSE(makeGrid(d, &m).ok());
  d = GridDesc{};
  d.sizeX = -1;
  CHECK_FALSE(makeGrid(d, &m).ok());
  d = GridDesc{};
  d.sizeZ = NAN;
  CHECK_FALSE(makeGrid(d, &m).ok());
  d = GridDesc{};
  d.dome = INFINITY;
  CHECK_FALSE(makeGrid(d, &m).ok());
}
