// References that do not depend on the solver (DESIGN 4).
#include <catch2/catch.hpp>

#include "tools/reference/elastica.hpp"

using namespace crease;

TEST_CASE("reference: the elastica reproduces the published tip drops of a cantilever under its own weight",
          "[physics][reference]") {
  CHECK(reference::elasticaTipDrop(1) == Approx(0.12347).margin(1e-4));
  CHECK(reference::elasticaTipDrop(3) == Approx(0.33965).margin(1e-4));
  CHECK(reference::elasticaTipDrop(5) == Approx(0.49591).margin(1e-4));
  CHECK(reference::elasticaTipDrop(10) == Approx(0.70020).margin(1e-4));
  // Small deflection: the linear beam's tip drop q L^4 / (8 B), alpha / 8 in units of L.
  CHECK(reference::elasticaTipDrop(0.01) == Approx(0.01 / 8).epsilon(1e-3));
}
