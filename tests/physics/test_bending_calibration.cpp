// Law: a plate of bending stiffness B rolled onto a cylinder of radius R stores
// B/2 * A / R^2 (DESIGN 1.3 calibration, k_b = B/3 per stencil).
#include <catch2/catch.hpp>
#include <cmath>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "systems/bending_kernel.hpp"

using namespace crease;

namespace {

// Energy per area of the interior stencils (those with no vertex on the sheet's edge),
// each stencil owning a third of its two triangles.
double interiorEnergyDensity(double R, bool axisAlongZ) {
  const float size = 0.1f;
  GridDesc d;
  d.sizeX = size;
  d.resolutionX = 21;
  d.resolutionZ = 23;
  d.sizeZ = size * std::sqrt(3.0f) / 2.0f * float(d.resolutionZ - 1) / float(d.resolutionX - 1);
  d.pattern = GridPattern::kEquilateral;
  GridMesh m;
  REQUIRE(makeGrid(d, &m).ok());
  SheetDesc s;
  s.positions = m.positions;
  s.triangles = m.triangles;
  s.material.bendingStiffness = 3e-4f;
  World w;
  SheetId id;
  REQUIRE(w.addSheet(s, &id).ok());
  WorldState& st = w.state();
  auto onEdge = [&](uint32_t i) {
    const Vec3f& p = st.particles.rest[i];
    return p.x() <= 1e-6f || p.x() >= size - 1e-6f || p.z() <= 1e-6f || p.z() >= d.sizeZ - 1e-6f;
  };
  // Roll isometrically: arc length along the bent direction becomes angle * R.
  std::vector<Vec3d> x(st.particles.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const Vec3d r = st.particles.rest[i].cast<double>();
    const double u = axisAlongZ ? r.x() : r.z();
    const double a = u / R;
    x[i] = axisAlongZ ? Vec3d(R * std::sin(a), R * (1 - std::cos(a)), r.z())
                      : Vec3d(r.x(), R * (1 - std::cos(a)), R * std::sin(a));
  }
  double energy = 0, area = 0;
  for (size_t k = 0; k < st.stencils.size(); ++k) {
    const auto& q = st.stencils.particles[k];
    if (onEdge(q[0]) || onEdge(q[1]) || onEdge(q[2]) || onEdge(q[3])) continue;
    const auto& K = st.stencils.K[k];
    const Vec3d v = bendingVector<double>({double(K[0]), double(K[1]), double(K[2]), double(K[3])}, x[q[0]], x[q[1]],
                                          x[q[2]], x[q[3]]);
    energy += v.squaredNorm() / (2.0 * double(st.stencils.compliance[k]));
    area += double(st.stencils.compliance[k]) * double(s.material.bendingStiffness) / 3.0;  // alpha_b = (A0 + A1) / B
  }
  REQUIRE(area > 0);
  return energy / area;
}

}  // namespace

TEST_CASE("calibration: an equilateral sheet rolled onto a cylinder stores B/2 A/R^2 (within 3%)",
          "[physics][bending]") {
  const double B = 3e-4;
  for (double R : {0.05, 0.2}) {
    for (bool alongZ : {true, false}) {
      INFO("R = " << R << ", cylinder axis along " << (alongZ ? "z" : "x"));
      const double expected = B / 2.0 / (R * R);
      CHECK(interiorEnergyDensity(R, alongZ) == Approx(expected).epsilon(0.03));
    }
  }
}
