// World::creaseOffset (metric crease_offset_m): where a sheet's yielded hinges lie.
#include <catch2/catch.hpp>
#include <cmath>

#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("crease offset: the weighted RMS distance of the yielded hinges' rest midpoints from the line",
          "[unit][plasticity]") {
  World world;
  SheetId id;
  // A 10 cm regular grid whose diagonals run along x = z.
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 6), kSystemStretch | kSystemBend | kSystemPlasticity), &id)
              .ok());
  const std::array<float, 4> diagonal = {0, 0, 0.1f, 0.1f};
  CHECK(std::isnan(world.creaseOffset(id, diagonal)));  // nothing yielded
  WorldState& w = stateOf(world);
  StencilStore& ss = w.stencils;
  const auto midpoint = [&](size_t s) { return (0.5f * (w.particles.rest[ss.particles[s][0]] + w.particles.rest[ss.particles[s][1]])).eval(); };
  const auto length = [&](size_t s) { return (w.particles.rest[ss.particles[s][0]] - w.particles.rest[ss.particles[s][1]]).norm(); };
  // Yield the hinges on the diagonal: no offset. Then one more, off it.
  size_t off = ss.size();
  double onWeight = 0;
  for (size_t s = 0; s < ss.size(); ++s) {
    const Vec3f m = midpoint(s);
    if (std::abs(m.x() - m.z()) < 1e-6f) {
      ss.plasticCurvature[s] = -20.0f, onWeight += 20.0 * length(s);
    } else if (off == ss.size() && std::abs(m.x() - 0.05f) < 1e-6f && std::abs(m.z() - 0.03f) < 1e-6f) {
      off = s;
    }
  }
  REQUIRE(onWeight > 0);
  REQUIRE(off < ss.size());
  CHECK(world.creaseOffset(id, diagonal) == Approx(0).margin(1e-7));
  ss.plasticCurvature[off] = 40.0f;  // its midpoint (0.05, 0.03) lies 0.02 / sqrt(2) from the line
  const double weight = 40.0 * length(off), distance = 0.02 / std::sqrt(2.0);
  CHECK(world.creaseOffset(id, diagonal) == Approx(distance * std::sqrt(weight / (weight + onWeight))).epsilon(1e-5));
  // The line is infinite: any two of its points give the same figure; a stale sheet gives NaN.
  CHECK(world.creaseOffset(id, {0.3f, 0.3f, 0.2f, 0.2f}) == Approx(world.creaseOffset(id, diagonal)).epsilon(1e-5));
  REQUIRE(world.removeSheet(id).ok());
  CHECK(std::isnan(world.creaseOffset(id, diagonal)));
}
