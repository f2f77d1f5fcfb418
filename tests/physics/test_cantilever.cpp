// The cantilever (tools/scenes/cantilever.json) where XPBD converges in float32: 12 rows of
// triangles along the strip, 16 substeps. There the settled tip drop is a property of the
// material, not of the solver's effort; plain PBD's is a property of the effort.
#include <catch2/catch.hpp>

#include "test_support.hpp"

using namespace crease;

namespace {

double settledDrop(const std::string& method, int iterations) {
  return test::runSceneFile("cantilever.json", {"duration=2", "solver.damping=4", "solver.substeps=16",
                                                "solver.iterations=" + std::to_string(iterations),
                                                "solver.method=" + method, "sheet.grid.resolution=[3,14]",
                                                "sheet.grid.size=[0.019245,0.1083333]"})
      .maxDrop;
}

}  // namespace

TEST_CASE("cantilever: once converged, XPBD's sag does not depend on the iteration count; PBD's does",
          "[physics][solver]") {
  const double xpbd50 = settledDrop("colored-gs", 50), xpbd200 = settledDrop("colored-gs", 200);
  const double pbd50 = settledDrop("pbd", 50), pbd200 = settledDrop("pbd", 200);
  INFO("tip drop at 50 / 200 iterations: xpbd " << xpbd50 << " / " << xpbd200 << " m, pbd " << pbd50 << " / "
                                                << pbd200 << " m");
  REQUIRE(xpbd50 > 0.03);  // it sags: 37 mm (the elastica says 30 mm: alpha 2.6, and 12 rows are coarse)
  CHECK(xpbd200 == Approx(xpbd50).epsilon(0.01));
  CHECK(pbd200 < 0.5 * pbd50);
}
