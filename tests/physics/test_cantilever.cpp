// The cantilever (tools/scenes/cantilever.json) on meshes where XPBD converges in float32:
// 6 and 12 rows of triangles along the strip, 16 substeps. There the settled tip drop is a
// property of the material and the mesh, not of the solver's effort; plain PBD's is a
// property of the effort.
#include <catch2/catch.hpp>
#include <cmath>

#include "test_support.hpp"
#include "tools/reference/elastica.hpp"

using namespace crease;

namespace {

// The settled tip drop with `rows` rows of equilateral triangles along the 10 cm free length
// (as tools/accuracy_speed builds them: the width stays 19.2 mm).
double settledDrop(const std::string& method, int iterations, int rows = 12) {
  const double dz = 0.1 / rows, dx = 2 * dz / std::sqrt(3.0);
  const int columns = int(std::lround(0.019245 / dx)) + 1;
  return test::runSceneFile("cantilever.json",
                            {"duration=2", "solver.damping=4", "solver.substeps=16",
                             "solver.iterations=" + std::to_string(iterations), "solver.method=" + method,
                             "sheet.grid.resolution=[" + std::to_string(columns) + "," + std::to_string(rows + 2) + "]",
                             "sheet.grid.size=[" + std::to_string((columns - 1) * dx) + "," +
                                 std::to_string((rows + 1) * dz) + "]"})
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

TEST_CASE("cantilever: converged, the error against the elastica falls as the mesh is refined",
          "[physics][solver]") {
  // paper80: alpha = q L^3 / B = 0.08 * 9.81 * 0.1^3 / 3e-4.
  const double reference = 0.1 * reference::elasticaTipDrop(0.08 * 9.81 * 1e-3 / 3e-4);
  const double coarse = settledDrop("colored-gs", 50, 6), fine = settledDrop("colored-gs", 50, 12);
  INFO("tip drop " << coarse << " m at 6 rows, " << fine << " m at 12, elastica " << reference << " m");
  // 38% and 23% too far here, falling at about first order in the row spacing. Issue 6's 2%
  // would need about 150 rows, where float32 no longer lets the solver converge.
  CHECK(std::abs(fine - reference) < 0.7 * std::abs(coarse - reference));
}
