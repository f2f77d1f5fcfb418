// Law: a plate of bending stiffness B rolled onto a cylinder of radius R stores
// B/2 * A / R^2 (DESIGN 1.3 calibration, k_b = B/3 per stencil).
#include <catch2/catch.hpp>
#include <cmath>

#include "tools/reference/cylinder.hpp"

using namespace crease;

TEST_CASE("calibration: an equilateral sheet rolled onto a cylinder stores B/2 A/R^2 (within 3%)",
          "[physics][bending]") {
  for (double R : {0.05, 0.2}) {
    for (double angle : {0.0, std::acos(-1.0) / 2}) {
      INFO("R = " << R << ", bent along " << (angle == 0 ? "x" : "z"));
      CHECK(reference::rolledEnergyRatio(GridPattern::kEquilateral, R, angle) == Approx(1.0).epsilon(0.03));
    }
  }
}

TEST_CASE("anisotropy: the equilateral grid bends alike in every direction, the regular grid does not",
          "[physics][bending]") {
  const double pi = std::acos(-1.0);
  double lo = 1e9, hi = 0, regularLo = 1e9, regularHi = 0;
  for (int k = 0; k < 12; ++k) {
    const double angle = pi * k / 12;
    const double e = reference::rolledEnergyRatio(GridPattern::kEquilateral, 0.1, angle);
    const double r = reference::rolledEnergyRatio(GridPattern::kRegular, 0.1, angle);
    lo = std::min(lo, e), hi = std::max(hi, e);
    regularLo = std::min(regularLo, r), regularHi = std::max(regularHi, r);
  }
  CHECK(lo > 0.98);
  CHECK(hi < 1.02);
  // Bergou's stencils on right triangles: bending across the diagonals stores about 3x.
  CHECK(regularHi / regularLo > 3.5);
}
