// Law: a plate of bending stiffness B rolled onto a cylinder of radius R stores
// B/2 * A / R^2 (DESIGN 1.3 calibration, k_b = B/3 per stencil).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>

#include "test_support.hpp"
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

TEST_CASE("bending: a compliant sheet stretching in its plane is held by its stretch alone, bent or not",
          "[physics][bending]") {
  // Gravity along -z, in the plane of a 10 cm sheet at y = 0 hung by its top row: every motion
  // stays in the plane. A compliant sheet's stencils bend along their normals only, so they add
  // no stiffness there. Bergou's full vector constraint did: it took the cells sheared beside
  // the pinned row for bending, and held the rubbery swing at a fifth of its stretch.
  auto hang = [](uint32_t systems) {
    SheetDesc s = test::gridSheet(test::squareGrid(0.1f, 9), systems);
    s.material.stretchCompliance = 1.0f;  // m/N
    World world;
    REQUIRE(world.setGravity({0, 0, -9.81f}).ok());
    SolverSettings solver;
    solver.substeps = 4, solver.iterations = 20;
    REQUIRE(world.setSolver(solver).ok());
    std::vector<uint32_t> top;
    for (uint32_t i = 0; i < s.positions.size(); ++i)
      if (s.positions[i].z > 0.099f) top.push_back(i);
    SheetId id;
    REQUIRE(world.addSheet(s, &id).ok());
    REQUIRE(world.pin(id, top).ok());
    for (int k = 0; k < 60; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
    std::vector<Vec3> x(world.particleCount(id));
    REQUIRE(world.copyPositions(id, x).ok());
    return std::make_pair(x, world.measure(id).maxEdgeStrain);
  };
  const auto [bent, bentStrain] = hang(kSystemStretch | kSystemBend);
  const auto [plain, plainStrain] = hang(kSystemStretch);
  CHECK(plainStrain > 0.05);  // it does stretch
  CHECK(bentStrain == Approx(plainStrain).epsilon(1e-6));
  double apart = 0;
  for (size_t i = 0; i < bent.size(); ++i)
    apart = std::max({apart, double(std::abs(bent[i].x - plain[i].x)), double(std::abs(bent[i].y - plain[i].y)),
                      double(std::abs(bent[i].z - plain[i].z))});
  CHECK(apart < 1e-7);  // m
}

TEST_CASE("bending: measure() knows a compliant sheet added since the last step", "[physics][bending]") {
  // The stencils' flags are set by the bake at the next step; measure() asks the sheet instead
  // (reading the flags read past their end here, which ASan reports).
  World world;
  SheetDesc a = test::gridSheet(test::squareGrid(0.1f, 5));
  a.material.stretchCompliance = 1.0f;
  SheetId first, second;
  REQUIRE(world.addSheet(a, &first).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  SheetDesc b = test::gridSheet(test::squareGrid(0.1f, 5, {0.2f, 0, 0}));
  b.material.stretchCompliance = 1.0f;
  REQUIRE(world.addSheet(b, &second).ok());
  const SheetMeasures m = world.measure(second);
  CHECK(m.finite);
  CHECK(m.bendingEnergy < 1e-12);  // flat
}
