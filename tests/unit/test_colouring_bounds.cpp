// Colour counts against the lower bound (the most constraints writing one particle).
#include <catch2/catch.hpp>
#include <random>

#include "crease/grid.hpp"
#include "systems/colouring_system.hpp"

using namespace crease;

namespace {

struct Counts {
  Colouring stretch, bend;
};

// Edges and stencils of a triangle list, built the way the world builds them.
Counts colour(const std::vector<Vec3>& positions, const std::vector<std::array<uint32_t, 3>>& triangles);

}  // namespace

#include "crease/world.hpp"
#include "engine/src/world_state.hpp"

namespace {

Counts colour(const std::vector<Vec3>& positions, const std::vector<std::array<uint32_t, 3>>& triangles) {
  World w;
  SheetDesc s;
  s.positions = positions;
  s.triangles = triangles;
  SheetId id;
  REQUIRE(w.addSheet(s, &id).ok());
  const WorldState& st = stateOf(w);
  const std::vector<uint8_t> written(st.particles.size(), 1);
  return {colourConstraints(std::span<const std::array<uint32_t, 2>>(st.edges.particles), written),
          colourConstraints(std::span<const std::array<uint32_t, 4>>(st.stencils.particles), written)};
}

Counts colourGrid(GridPattern pattern, int n) {
  GridDesc d;
  d.resolutionX = d.resolutionZ = n;
  d.pattern = pattern;
  GridMesh m;
  REQUIRE(makeGrid(d, &m).ok());
  return colour(m.positions, m.triangles);
}

}  // namespace

TEST_CASE("colouring: regular grids need at most 7 stretch and 14 bend colours", "[unit][colouring]") {
  for (int n : {11, 64, 256}) {
    const Counts c = colourGrid(GridPattern::kRegular, n);
    INFO("n = " << n);
    CHECK(c.stretch.colours <= 7);
    CHECK(c.bend.colours <= 14);
    CHECK(c.stretch.colours >= c.stretch.lowerBound);
  }
}

TEST_CASE("colouring: alternating grids need at most 8 stretch and 17 bend colours", "[unit][colouring]") {
  for (int n : {11, 64, 128, 256, 512}) {
    const Counts c = colourGrid(GridPattern::kAlternating, n);
    INFO("n = " << n);
    CHECK(c.stretch.colours <= 8);
    CHECK(c.bend.lowerBound == 16);
    CHECK(c.bend.colours <= 17);
  }
}

TEST_CASE("colouring: irregular meshes stay within 2 colours of the lower bound", "[unit][colouring]") {
  // A grid whose cells take a random diagonal (vertex valence 3 to 8) ...
  const int n = 40;
  std::vector<Vec3> positions;
  std::mt19937 random(7);
  std::uniform_real_distribution<float> jitter(-0.2f, 0.2f);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      positions.push_back({float(i) + (i > 0 && i < n - 1 ? jitter(random) : 0.0f), 0.0f,
                           float(j) + (j > 0 && j < n - 1 ? jitter(random) : 0.0f)});
  std::vector<std::array<uint32_t, 3>> triangles;
  std::bernoulli_distribution flip(0.5);
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i), b = a + 1, d = a + uint32_t(n), c = d + 1;
      if (flip(random)) {
        triangles.push_back({a, d, b});
        triangles.push_back({b, d, c});
      } else {
        triangles.push_back({a, c, b});
        triangles.push_back({a, d, c});
      }
    }
  const Counts grid = colour(positions, triangles);
  CHECK(grid.stretch.colours <= grid.stretch.lowerBound + 2);
  CHECK(grid.bend.colours <= grid.bend.lowerBound + 2);

  // ... and a disc fanned around a centre of valence 24, with a ring around it.
  std::vector<Vec3> disc = {{0, 0, 0}};
  std::vector<std::array<uint32_t, 3>> fan;
  const int spokes = 24;
  for (int ring = 1; ring <= 2; ++ring)
    for (int k = 0; k < spokes; ++k) {
      const float a = 6.2831853f * float(k) / spokes;
      disc.push_back({float(ring) * std::cos(a), 0.0f, float(ring) * std::sin(a)});
    }
  for (uint32_t k = 0; k < uint32_t(spokes); ++k) {
    const uint32_t i1 = 1 + k, i2 = 1 + (k + 1) % spokes, o1 = i1 + spokes, o2 = i2 + spokes;
    fan.push_back({0, i2, i1});
    fan.push_back({i1, i2, o2});
    fan.push_back({i1, o2, o1});
  }
  const Counts d = colour(disc, fan);
  CHECK(d.stretch.lowerBound == spokes);  // the centre's spokes
  CHECK(d.stretch.colours <= d.stretch.lowerBound + 2);
  CHECK(d.bend.colours <= d.bend.lowerBound + 2);
}
