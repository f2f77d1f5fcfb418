// Bergou's isometric bending kernel (DESIGN 1.3), checked against calculus and geometry.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "systems/bending_kernel.hpp"

using namespace crease;

namespace {

//            x2
//           /  \     (a general, non-symmetric stencil in the x-z plane)
//        x0 ---- x1
//           \  /      hinge x0-x1
//            x3
struct Stencil {
  Vec3d x[4];
};
Stencil flatStencil() {
  return {{Vec3d(0, 0, 0), Vec3d(1.0, 0, 0.1), Vec3d(0.35, 0, 0.9), Vec3d(0.6, 0, -0.8)}};
}

// Folds the stencil isometrically: x3 turns by theta about the hinge x0-x1.
Stencil folded(const Stencil& s, double theta) {
  const Vec3d axis = (s.x[1] - s.x[0]).normalized();
  const Eigen::AngleAxisd turn(theta, axis);
  Stencil f = s;
  f.x[3] = s.x[0] + turn * (s.x[3] - s.x[0]);
  return f;
}

double energy(const BendingRest<double>& r, const Stencil& s) {
  return bendingEnergy<double>(r, s.x[0], s.x[1], s.x[2], s.x[3]);
}

}  // namespace

TEST_CASE("bending: energy and gradient match finite differences", "[unit][bending]") {
  const Stencil rest = flatStencil();
  const BendingRest<double> r = bendingRest<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]);
  Stencil s = folded(rest, 0.7);
  s.x[2] += Vec3d(0.01, -0.02, 0.03);  // and a non-isometric perturbation
  // Analytic gradient of E = 3/(2A) |v|^2 is dE/dx_i = 3/A K_i v.
  const Vec3d v = bendingVector<double>(r.K, s.x[0], s.x[1], s.x[2], s.x[3]);
  const double h = 1e-6;
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c) {
      Stencil plus = s, minus = s;
      plus.x[i][c] += h;
      minus.x[i][c] -= h;
      const double numeric = (energy(r, plus) - energy(r, minus)) / (2 * h);
      const double analytic = 3.0 / r.areaSum * r.K[i] * v[c];
      CHECK(numeric == Approx(analytic).epsilon(1e-6).margin(1e-9));
    }
}

TEST_CASE("bending: a flat stencil has zero energy and zero gradient", "[unit][bending]") {
  const Stencil s = flatStencil();
  const BendingRest<double> r = bendingRest<double>(s.x[0], s.x[1], s.x[2], s.x[3]);
  double sumK = r.K[0] + r.K[1] + r.K[2] + r.K[3];
  CHECK(std::abs(sumK) < 1e-12);  // translation invariance of v
  const Vec3d v = bendingVector<double>(r.K, s.x[0], s.x[1], s.x[2], s.x[3]);
  CHECK(v.norm() < 1e-12);  // the gradient 3/A K_i v vanishes with v
  CHECK(energy(r, s) < 1e-24);
}

TEST_CASE("bending: energy is unchanged by rigid rotation and translation", "[unit][bending]") {
  const Stencil rest = flatStencil();
  const BendingRest<double> r = bendingRest<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]);
  const Stencil s = folded(rest, 1.1);
  const double e0 = energy(r, s);
  REQUIRE(e0 > 0);
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(0.9, Vec3d(1, 2, 3).normalized())).toRotationMatrix();
  const Vec3d shift(0.3, -2.0, 5.0);
  Stencil moved = s;
  for (auto& p : moved.x) p = rot * p + shift;
  CHECK(std::abs(energy(r, moved) - e0) <= 1e-9 * e0);

  // The same in float32, the storage precision.
  const BendingRest<float> rf = bendingRest<float>(rest.x[0].cast<float>(), rest.x[1].cast<float>(),
                                                   rest.x[2].cast<float>(), rest.x[3].cast<float>());
  auto energyF = [&](const Stencil& st) {
    return bendingEnergy<float>(rf, st.x[0].cast<float>(), st.x[1].cast<float>(), st.x[2].cast<float>(),
                                st.x[3].cast<float>());
  };
  const float ef = energyF(s);
  CHECK(std::abs(energyF(moved) - ef) <= 1e-5f * ef);
}

TEST_CASE("bending: a hinge folded by theta has |v| = 2 |e0| sin(theta/2)", "[unit][bending]") {
  const Stencil rest = flatStencil();
  const BendingRest<double> r = bendingRest<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]);
  for (double deg : {1.0, 10.0, 45.0, 90.0, 150.0, 179.0}) {
    const double theta = deg * std::numbers::pi / 180.0;
    const Stencil s = folded(rest, theta);
    const Vec3d v = bendingVector<double>(r.K, s.x[0], s.x[1], s.x[2], s.x[3]);
    INFO("theta = " << deg << " deg");
    CHECK(v.norm() == Approx(2.0 * r.hingeLength * std::sin(theta / 2)).epsilon(1e-9));
    CHECK(std::abs(dihedralAngle<double>(s.x[0], s.x[1], s.x[2], s.x[3])) == Approx(theta).epsilon(1e-9));
  }
}

TEST_CASE("bending: one projection of an isolated stencil with r = 0 is exact", "[unit][bending]") {
  const Stencil rest = flatStencil();
  const BendingRest<double> r = bendingRest<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]);
  Stencil s = folded(rest, 0.8);
  const double w[4] = {1.0, 2.0, 0.5, 1.5}, zero[3] = {0, 0, 0};
  double lambda[3] = {0, 0, 0};
  projectBending<double>(s.x[0].data(), s.x[1].data(), s.x[2].data(), s.x[3].data(), r.K.data(), w, zero, 0.0, lambda);
  CHECK(bendingVector<double>(r.K, s.x[0], s.x[1], s.x[2], s.x[3]).norm() < 1e-12);
}

TEST_CASE("bending: the signed dihedral angle tells a mountain fold from a valley fold", "[unit][bending]") {
  const Stencil rest = flatStencil();
  const Stencil up = folded(rest, 0.5), down = folded(rest, -0.5);
  const double a = dihedralAngle<double>(up.x[0], up.x[1], up.x[2], up.x[3]);
  const double b = dihedralAngle<double>(down.x[0], down.x[1], down.x[2], down.x[3]);
  CHECK(a == Approx(-b));
  CHECK(std::abs(a) == Approx(0.5));
  CHECK(dihedralAngle<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]) == Approx(0.0).margin(1e-12));
}

TEST_CASE("bending: the sliver guard caps a stencil's cotangent weights and keeps its rest flat", "[unit][bending]") {
  // A hinge from (0,0,0) to (1,0,0) with wings at (0.5, 0, 0.004) and (0.5, 0, -1): the first
  // triangle's angles at the hinge are 0.46 degrees (cotangent 125).
  const Eigen::Vector3d x0(0, 0, 0), x1(1, 0, 0), x2(0.5, 0, 0.004), x3(0.5, 0, -1);
  const BendingRest<double> r = bendingRest<double>(x0, x1, x2, x3);
  const double limit = 1.0 / std::tan(kMinStencilAngleDeg * 3.14159265358979323846 / 180.0);
  double largest = 0;
  for (double k : r.K) largest = std::max(largest, std::abs(k));
  CHECK(largest <= 2 * limit * (1 + 1e-12));  // K_i sums two cotangents, each capped
  CHECK(largest > 0.5 * limit);               // scaled down to the cap, not dropped
  CHECK(bendingVector<double>(r.K, x0, x1, x2, x3).norm() < 1e-12);  // the flat rest stays flat
  CHECK(r.K[0] + r.K[1] + r.K[2] + r.K[3] == Approx(0).margin(1e-12));  // translations cost nothing
  // A well-shaped stencil keeps its exact weights (cot 45 degrees = 1 on a regular grid).
  const BendingRest<double> g = bendingRest<double>(x0, x1, {0, 0, 1}, {1, 0, -1});
  CHECK(g.K[0] == Approx(1.0));
  CHECK(g.K[1] == Approx(1.0));
}

TEST_CASE("bending: along its normal, an isometric fold gets the full projection and an in-plane distortion none",
          "[unit][bending]") {
  // The bending of compliant sheets (projectBendingAlongNormal): Bergou's v lies along the
  // bisector normal while the stencil bends isometrically, so both projections agree; moving
  // a wing within the plane gives v an in-plane part, which only the full projection resists.
  const Stencil rest = flatStencil();
  const BendingRest<double> r = bendingRest<double>(rest.x[0], rest.x[1], rest.x[2], rest.x[3]);
  const double w[4] = {1.0, 2.0, 0.5, 1.5}, zero[3] = {0, 0, 0};
  for (double deg : {10.0, 45.0, 89.0, 91.0, 150.0, 179.0}) {  // both of bisectorNormal's branches
    INFO("theta = " << deg << " deg");
    const Stencil start = folded(rest, deg * std::numbers::pi / 180.0);
    Vec3d m = Vec3d::Zero();
    REQUIRE(bisectorNormal<double>(start.x[0].data(), start.x[1].data(), start.x[2].data(), start.x[3].data(), m.data()));
    m.normalize();
    CHECK(std::abs(m.dot((start.x[1] - start.x[0]).normalized())) < 1e-12);  // across the hinge
    // A multiplier along m, as the projection along the normal leaves it.
    const Vec3d lambda0 = 0.01 * m;
    Stencil full = start, normal = start;
    double lambdaFull[3] = {lambda0.x(), lambda0.y(), lambda0.z()}, lambdaNormal[3] = {lambda0.x(), lambda0.y(), lambda0.z()};
    projectBending<double>(full.x[0].data(), full.x[1].data(), full.x[2].data(), full.x[3].data(), r.K.data(), w, zero,
                           0.3, lambdaFull);
    projectBendingAlongNormal<double>(normal.x[0].data(), normal.x[1].data(), normal.x[2].data(), normal.x[3].data(),
                                      r.K.data(), w, zero, 0.3, lambdaNormal);
    for (int i = 0; i < 4; ++i) CHECK((normal.x[i] - full.x[i]).norm() < 1e-12);
    for (int c = 0; c < 3; ++c) CHECK(lambdaNormal[c] == Approx(lambdaFull[c]).margin(1e-12));
    CHECK((normal.x[3] - start.x[3]).norm() > 1e-3);  // it did move
  }
  Stencil distorted = flatStencil();
  distorted.x[2] += Vec3d(0.1, 0, -0.05);
  Stencil full = distorted, normal = distorted;
  double lambdaFull[3] = {0, 0, 0}, lambdaNormal[3] = {0, 0, 0};
  projectBending<double>(full.x[0].data(), full.x[1].data(), full.x[2].data(), full.x[3].data(), r.K.data(), w, zero,
                         0.0, lambdaFull);
  projectBendingAlongNormal<double>(normal.x[0].data(), normal.x[1].data(), normal.x[2].data(), normal.x[3].data(),
                                    r.K.data(), w, zero, 0.0, lambdaNormal);
  CHECK((full.x[2] - distorted.x[2]).norm() > 1e-3);
  for (int i = 0; i < 4; ++i) CHECK(normal.x[i] == distorted.x[i]);
  for (double l : lambdaNormal) CHECK(l == 0.0);
  // A bent and distorted stencil: one projection with alpha~ = 0 removes v's normal part
  // (the normal of the positions it started from), and leaves its in-plane part.
  Stencil both = folded(distorted, 0.6);
  Vec3d m = Vec3d::Zero();
  REQUIRE(bisectorNormal<double>(both.x[0].data(), both.x[1].data(), both.x[2].data(), both.x[3].data(), m.data()));
  m.normalize();
  const Vec3d before = bendingVector<double>(r.K, both.x[0], both.x[1], both.x[2], both.x[3]);
  double lambda[3] = {0, 0, 0};
  projectBendingAlongNormal<double>(both.x[0].data(), both.x[1].data(), both.x[2].data(), both.x[3].data(), r.K.data(),
                                    w, zero, 0.0, lambda);
  const Vec3d after = bendingVector<double>(r.K, both.x[0], both.x[1], both.x[2], both.x[3]);
  CHECK(std::abs(before.dot(m)) > 0.1);
  CHECK(std::abs(after.dot(m)) < 1e-12);
  CHECK((after - after.dot(m) * m - (before - before.dot(m) * m)).norm() < 1e-12);
  // A collapsed wing has no normal: nothing moves, nothing becomes non-finite.
  Stencil collapsed = flatStencil();
  collapsed.x[2] = 0.5 * (collapsed.x[0] + collapsed.x[1]);
  const Stencil untouched = collapsed;
  projectBendingAlongNormal<double>(collapsed.x[0].data(), collapsed.x[1].data(), collapsed.x[2].data(),
                                    collapsed.x[3].data(), r.K.data(), w, zero, 0.0, lambda);
  for (int i = 0; i < 4; ++i) CHECK(collapsed.x[i] == untouched.x[i]);
}
