// The coarse correction (SolverSettings::coarseCorrection): once a substep, a flat
// inextensible sheet moves by a bilinear field over a coarse grid on its rest plane, one damped
// Gauss-Newton step of its edges, leaving pinned, driven and contacting particles in place.
#include <catch2/catch.hpp>

#include <cmath>

#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

// A 21 x 21 sheet (0.2 m) in the x-z plane with the coarse correction on, baked by one step;
// `pinned` pins its first particle.
struct CorrectedSheet {
  World world;
  SheetId id;
  explicit CorrectedSheet(bool pinned) {
    SolverSettings s;
    s.coarseCorrection = true;
    REQUIRE(world.setSolver(s).ok());
    REQUIRE(world.setGravity({0, 0, 0}).ok());
    REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.2f, 21)), &id).ok());
    if (pinned) {
      const uint32_t first = 0;
      REQUIRE(world.pin(id, std::span(&first, 1)).ok());
    }
    REQUIRE(world.step(1.0f / 60).ok());
  }
  WorldState& state() { return world.state(); }
  // Sum over edges of (|x_a - x_b| - L)^2 at the predicted positions.
  double error() {
    const WorldState& w = state();
    double sum = 0;
    for (size_t e = 0; e < w.edges.size(); ++e) {
      const auto [a, b] = w.edges.particles[e];
      const double c = (w.particles.p(a) - w.particles.p(b)).norm() - w.edges.restLength[e];
      sum += c * c;
    }
    return sum;
  }
  void correct(std::span<const BoxContact> box = {}, std::span<const SelfContact> self = {}) {
    WorldState& w = state();
    REQUIRE(w.coarseGrids.size() == 1);
    applyCoarseCorrection(w.particles, w.edges, w.coarseGrids[0], box, self, w.coarseScratch);
  }
};

}  // namespace

TEST_CASE("coarse correction: a grid of at most 9 x 9 nodes on a flat sheet, none on a curved one", "[unit][coarse]") {
  CorrectedSheet flat(false);
  const WorldState& w = flat.state();
  REQUIRE(w.coarseGrids.size() == 1);
  const CoarseGrid& g = w.coarseGrids[0];
  CHECK(g.nodes == 25);  // 5 x 5: nodes five mean edges (1 cm and their diagonals) apart
  CHECK(g.edges.size() == w.edges.size());
  for (size_t i = 0; i < g.weight.size(); ++i)
    CHECK(g.weight[i][0] + g.weight[i][1] + g.weight[i][2] + g.weight[i][3] == Approx(1.0f));
  // A 256 x 256 sheet still gets 9 x 9.
  ParticleStore big;
  big.resize(256 * 256);
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) {
      big.rest[size_t(r) * 256 + c] = Vec3f(c / 255.0f, 0.5f, r / 255.0f);
      big.predicted[size_t(r) * 256 + c] = Vec4f(c / 255.0f, 0.5f, r / 255.0f, 1.0f);
    }
  CHECK(buildCoarseGrid(big, 0, 256 * 256, 1.0f / 255, 1e-3f).nodes == 81);
  // The same sheet rolled into a half cylinder has none.
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) {
      const float a = 3.14159f * c / 255.0f;
      big.rest[size_t(r) * 256 + c] = Vec3f(std::cos(a), std::sin(a), r / 255.0f);
    }
  CHECK(buildCoarseGrid(big, 0, 256 * 256, 1.0f / 255, 1e-3f).nodes == 0);
  // Off, nothing is built.
  World plain;
  SheetId id;
  REQUIRE(plain.addSheet(test::gridSheet(test::squareGrid(0.2f, 21)), &id).ok());
  REQUIRE(plain.step(1.0f / 60).ok());
  CHECK(plain.state().coarseGrids.empty());
}

TEST_CASE("coarse correction: cuts a smooth stretch, leaves pins and contacts, and moves no sheet at rest", "[unit][coarse]") {
  CorrectedSheet sheet(true);
  WorldState& w = sheet.state();
  ParticleStore& ps = w.particles;
  std::vector<Vec3f> rest(ps.size());
  for (size_t i = 0; i < ps.size(); ++i) rest[i] = ps.p(i);
  // At rest (any rigid motion of the rest shape), nothing moves.
  const Eigen::Matrix3f turn = Eigen::AngleAxisf(0.7f, Vec3f(1, 2, 3).normalized()).toRotationMatrix();
  for (size_t i = 0; i < ps.size(); ++i) ps.p(i) = turn * rest[i] + Vec3f(0.3f, -0.1f, 0.2f);
  std::vector<Vec3f> before(ps.size());
  for (size_t i = 0; i < ps.size(); ++i) before[i] = ps.p(i);
  sheet.correct();
  double moved = 0;
  for (size_t i = 0; i < ps.size(); ++i) moved = std::max(moved, double((ps.p(i) - before[i]).norm()));
  CHECK(moved < 1e-6);

  // A smooth stretch, 0.5% along x (a millimetre at the far side: within the step's bound),
  // with one particle in a box contact and four in a self contact.
  for (size_t i = 0; i < ps.size(); ++i) ps.p(i) = Vec3f(rest[i].x() * 1.005f, rest[i].y(), rest[i].z());
  const uint32_t boxed = 220, layered = 300;  // the middle, and a particle beside it
  BoxContact box{};
  box.particle = boxed;
  SelfContact self{};
  self.particles = {layered, layered + 1, layered + 21, layered + 22};
  for (size_t i = 0; i < ps.size(); ++i) before[i] = ps.p(i);
  const double error = sheet.error();
  sheet.correct(std::span(&box, 1), std::span(&self, 1));
  CHECK(sheet.error() < 0.5 * error);
  CHECK(ps.p(0) == before[0]);  // pinned
  CHECK(ps.p(boxed) == before[boxed]);
  for (uint32_t i : self.particles) CHECK(ps.p(i) == before[i]);
  // A particle far from the three moved, and none moved more than the step allows.
  CHECK((ps.p(440) - before[440]).norm() > 1e-4f);
  moved = 0;
  for (size_t i = 0; i < ps.size(); ++i) moved = std::max(moved, double((ps.p(i) - before[i]).norm()));
  CHECK(moved <= w.coarseGrids[0].maxStep * 1.0001);
}

TEST_CASE("coarse correction: on a free sheet it keeps the centre of mass", "[unit][coarse]") {
  CorrectedSheet sheet(false);
  ParticleStore& ps = sheet.state().particles;
  // A smooth in-plane bulge: particles pushed out from the centre by up to 2 mm.
  for (size_t i = 0; i < ps.size(); ++i) {
    Vec3f p = ps.p(i);
    const float r = std::hypot(p.x() - 0.1f, p.z() - 0.1f);
    ps.p(i) = p + 0.02f * r * Vec3f(p.x() - 0.1f, 0, p.z() - 0.1f);
  }
  Vec3d centre = Vec3d::Zero(), centreAfter = Vec3d::Zero();
  double shift = 0;
  std::vector<Vec3f> before(ps.size());
  for (size_t i = 0; i < ps.size(); ++i) before[i] = ps.p(i), centre += ps.p(i).cast<double>();
  const double error = sheet.error();
  sheet.correct();
  CHECK(sheet.error() < error);
  for (size_t i = 0; i < ps.size(); ++i)
    centreAfter += ps.p(i).cast<double>(), shift = std::max(shift, double((ps.p(i) - before[i]).norm()));
  REQUIRE(shift > 1e-5);  // it moved the sheet
  CHECK((centreAfter - centre).norm() / double(ps.size()) < 1e-3 * shift);  // equal masses
}

TEST_CASE("coarse correction: the L's arm ends under 5% strained at 2 x 20, 7.6% without, the same at any thread count", "[physics][coarse]") {
  // The stress suite's L (its scene turns the correction on): the lower edge below the arm's
  // root carries the arm's weight in the sheet's plane, which 40 sweeps a step do not converge.
  const Metrics off = test::runSceneFile("stress/lshape.json", {"solver.coarse_correction=false"});
  const Metrics on = test::runSceneFile("stress/lshape.json");
  const Metrics twoThreads = test::runSceneFile("stress/lshape.json", {}, 2);
  CHECK(off.maxEdgeStrain > 0.07);
  CHECK(on.maxEdgeStrain < 0.05);  // 0.025 measured
  CHECK(on.peakEdgeStrain <= off.peakEdgeStrain);
  CHECK(on.maxMechanicalEnergyGain == 0.0);
  CHECK(on.maxSelfIntersections == 0);
  CHECK(twoThreads.stateHash == on.stateHash);
}
