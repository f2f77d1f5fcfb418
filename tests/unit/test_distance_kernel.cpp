// XPBD distance constraint (DESIGN 1.2).
#include <catch2/catch.hpp>

#include "ecs/vec.hpp"
#include "systems/distance_kernel.hpp"

using namespace crease;

TEST_CASE("distance: a hard constraint is satisfied in one projection, split by inverse mass", "[unit][stretch]") {
  Vec3d a(0, 0, 0), b(2, 0, 0);
  const double wa = 1.0, wb = 3.0;
  projectDistance<double>(a.data(), b.data(), wa, wb, 1.0, 0.0, 0.0);
  CHECK((a - b).norm() == Approx(1.0).epsilon(1e-12));
  // The centre of mass (weights 1/w) does not move: momentum is conserved.
  const Vec3d com = (a / wa + b / wb) / (1 / wa + 1 / wb);
  CHECK(com.x() == Approx((0.0 / wa + 2.0 / wb) / (1 / wa + 1 / wb)));
}

TEST_CASE("distance: compliance makes the correction partial, as XPBD prescribes", "[unit][stretch]") {
  Vec3d a(0, 0, 0), b(2, 0, 0);
  const double alphaTilde = 2.0;  // alpha / h^2
  const double dl = projectDistance<double>(a.data(), b.data(), 1.0, 1.0, 1.0, alphaTilde, 0.0);
  // dlambda = -C / (wa + wb + alpha~) = -1 / 4
  CHECK(dl == Approx(-0.25));
  CHECK((a - b).norm() == Approx(1.5));
}

TEST_CASE("distance: pinned pairs and coincident points are left alone", "[unit][stretch]") {
  Vec3d a(0, 0, 0), b(2, 0, 0);
  CHECK(projectDistance<double>(a.data(), b.data(), 0.0, 0.0, 1.0, 0.0, 0.0) == 0.0);
  Vec3d c(1, 1, 1), d(1, 1, 1);
  CHECK(projectDistance<double>(c.data(), d.data(), 1.0, 1.0, 1.0, 0.0, 0.0) == 0.0);
  CHECK(c.allFinite());
}
