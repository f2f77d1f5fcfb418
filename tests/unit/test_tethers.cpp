// The long-range attachments' projection: the nearest point of two balls, exactly.
#include <catch2/catch.hpp>
#include <random>

#include "systems/tether_system.hpp"

using namespace crease;

TEST_CASE("tethers: the projection finds the nearest point of the two balls", "[unit][tethers]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const auto random = [&] { return Vec3f(u(rng), u(rng), u(rng)); };
  int onCircle = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3f a0 = random(), a1 = random(), p = 2.0f * random();
    const float gap = (a1 - a0).norm();
    // Overlapping balls, from barely touching (the hung sheet's top edge) to nested.
    const float l0 = 0.2f + 0.8f * std::abs(u(rng)), l1 = std::max(gap - l0, 0.0f) + 0.01f + 0.5f * std::abs(u(rng));
    const Vec3f q = nearestInTwoBalls(p, a0, l0, a1, l1);
    CHECK((q - a0).norm() <= l0 * (1 + 1e-5f));
    CHECK((q - a1).norm() <= l1 * (1 + 1e-5f));
    if ((p - a0).norm() > l0 && (p - a1).norm() > l1 && std::abs((q - a0).norm() - l0) < 1e-5f &&
        std::abs((q - a1).norm() - l1) < 1e-5f)
      ++onCircle;
    // No feasible point of a fine random cloud around q is nearer to p.
    const float best = (q - p).norm();
    for (int k = 0; k < 2000; ++k) {
      const Vec3f c = q + 0.05f * random();
      if ((c - a0).norm() <= l0 && (c - a1).norm() <= l1) CHECK((c - p).norm() >= best - 1e-5f);
    }
  }
  CHECK(onCircle > 10);  // the circle case is exercised, not just the single-ball ones
}

TEST_CASE("tethers: a point between two barely overlapping balls lands where they meet", "[unit][tethers]") {
  // The middle of the top edge of a sheet hung from two corners 0.2 m apart, after gravity
  // moved it 3 mm down: it goes back to the midpoint, not part way as alternating would.
  const Vec3f q = nearestInTwoBalls({0.1f, -0.003f, 0}, {0, 0, 0}, 0.1f, {0.2f, 0, 0}, 0.1f);
  CHECK(q.x() == Approx(0.1f).margin(1e-6));
  CHECK(q.y() == Approx(0.0f).margin(1e-6));
  CHECK(q.z() == Approx(0.0f).margin(1e-6));
}
