// The cantilever (tools/scenes/cantilever.json: paper80, 10 cm free, 3.85 cm wide, clamped by
// two rows) on meshes where XPBD converges in float32. There the settled tip drop is a
// property of the material and the mesh, not of the solver's effort; plain PBD's is a
// property of the effort. The reference is the elastica (tools/reference/elastica.hpp).
#include <catch2/catch.hpp>
#include <cmath>

#include "test_support.hpp"
#include "tools/reference/elastica.hpp"

using namespace crease;

namespace {

struct Settings {
  std::string method = "colored-gs";
  int substeps = 16, iterations = 50;
  int rows = 12;         // rows of equilateral triangles along the 10 cm free length
  double alpha = 2.616;  // q L^3 / B; paper80's own: 0.08 * 9.81 * 0.1^3 / 3e-4
  double chebyshevRho = 0;
};

// The settled tip drop, m, built as tools/accuracy_speed builds the mesh.
double settledDrop(const Settings& s) {
  const double dz = 0.1 / s.rows, dx = 2 * dz / std::sqrt(3.0);
  const int columns = int(std::lround(0.03849 / dx)) + 1;
  const double density = s.alpha * 3e-4 / (9.81 * 1e-3);
  return test::runSceneFile("cantilever.json",
                            {"duration=2", "solver.damping=4", "solver.substeps=" + std::to_string(s.substeps),
                             "solver.iterations=" + std::to_string(s.iterations), "solver.method=" + s.method,
                             "solver.chebyshev_rho=" + std::to_string(s.chebyshevRho),
                             "sheet.material.density=" + std::to_string(density),
                             "sheet.grid.resolution=[" + std::to_string(columns) + "," + std::to_string(s.rows + 2) + "]",
                             "sheet.grid.size=[" + std::to_string((columns - 1) * dx) + "," +
                                 std::to_string((s.rows + 1) * dz) + "]"})
      .maxDrop;
}

double elastica(double alpha) { return 0.1 * reference::elasticaTipDrop(alpha); }

}  // namespace

TEST_CASE("cantilever: once converged, XPBD's sag does not depend on the iteration count, while PBD's does",
          "[physics][solver]") {
  Settings s;
  const double xpbd50 = settledDrop(s);
  s.iterations = 200;
  const double xpbd200 = settledDrop(s);
  s.method = "pbd";
  const double pbd200 = settledDrop(s);
  s.iterations = 50;
  const double pbd50 = settledDrop(s);
  INFO("tip drop at 50 / 200 iterations: xpbd " << xpbd50 << " / " << xpbd200 << " m, pbd " << pbd50 << " / "
                                                << pbd200 << " m");
  REQUIRE(xpbd50 > 0.03);  // it sags (the elastica: 30 mm)
  CHECK(xpbd200 == Approx(xpbd50).epsilon(0.01));
  CHECK(pbd200 < 0.5 * pbd50);
}

TEST_CASE("cantilever: Chebyshev acceleration converges to XPBD's sag, and sooner", "[physics][solver]") {
  Settings s;
  s.iterations = 200;
  const double converged = settledDrop(s);
  s.chebyshevRho = 0.85;
  const double accelerated200 = settledDrop(s);
  s.iterations = 10;
  const double accelerated10 = settledDrop(s);
  s.chebyshevRho = 0;
  const double plain10 = settledDrop(s);
  INFO("tip drop: converged " << converged << " m; accelerated at 200 / 10 iterations " << accelerated200 << " / "
                              << accelerated10 << " m; plain at 10 " << plain10 << " m");
  CHECK(accelerated200 == Approx(converged).epsilon(0.01));
  CHECK(std::abs(accelerated10 - converged) < std::abs(plain10 - converged));
}

// [long]: a converged run (8 s here, 113 s under ASan), left out of .ci/run's sanitized pass.
TEST_CASE("cantilever: converged, alpha 3 hangs within 2% of the elastica, closer as the mesh is refined",
          "[physics][solver][long]") {
  // 24 rows: 128 substeps x 100 iterations converge this mesh in float32 (0.5% off; 96 x 100
  // is 1.9% to 2.1% off, depending on the colouring's order); 12 rows converge at 32 x 100.
  Settings s;
  s.alpha = 3, s.iterations = 100;
  s.rows = 12, s.substeps = 32;
  const double coarse = settledDrop(s);
  s.rows = 24, s.substeps = 128;
  const double fine = settledDrop(s);
  const double reference = elastica(3);
  INFO("tip drop " << coarse << " m at 12 rows, " << fine << " m at 24, elastica " << reference << " m");
  CHECK(fine == Approx(reference).epsilon(0.02));
  CHECK(std::abs(fine - reference) < 0.5 * std::abs(coarse - reference));
}
