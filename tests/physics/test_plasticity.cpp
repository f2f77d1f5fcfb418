// Plasticity and damage (DESIGN 1.4): folds that stay folded, and only past yield.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "systems/bending_kernel.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

// One hinge, the diagonal of a 10 cm square:
//
//   x3 ------ x1        triangle 0 = (x0, x1, x2) stays pinned;
//   |  tri 1 / |        x3 is turned about the hinge x0-x1 by a handle,
//   |      /   |        then let go.
//   |   /  tri0|
//   x0 ------ x2
struct Hinge {
  World world;
  SheetId sheet;
  double height = 0;  // d = (A0 + A1) / |e0|, m

  Hinge(double curvature, double hold, double release) {
    const float s = 0.1f;
    SheetDesc d;
    d.positions = {{0, 0, 0}, {s, 0, s}, {s, 0, 0}, {0, 0, s}};
    d.triangles = {{0, 1, 2}, {1, 0, 3}};
    d.systems = kSystemStretch | kSystemBend | kSystemPlasticity | kSystemDamage;
    REQUIRE(world.addSheet(d, &sheet).ok());
    height = 2 * (0.5 * s * s) / (std::sqrt(2.0) * s);
    const uint32_t fixed[3] = {0, 1, 2};
    REQUIRE(world.pin(sheet, fixed).ok());
    REQUIRE(world.setGravity({0, 0, 0}).ok());
    SolverSettings solver;
    solver.iterations = 20;
    solver.substeps = 2;
    solver.damping = 5.0f;
    REQUIRE(world.setSolver(solver).ok());
    // x3 moves along its circle about the hinge up to the angle of the wanted curvature.
    const double theta = curvature * height;
    const Vec3d axis = Vec3d(1, 0, 1).normalized(), x3(0, 0, s);
    HandleDesc h;
    h.sheet = sheet;
    h.particles = {3};
    for (int k = 0; k <= 20; ++k) {
      const double a = theta * k / 20.0;
      const Vec3d p = Eigen::AngleAxisd(a, axis) * x3;
      h.keys.push_back({float(hold * k / 20.0), {float(p.x() - x3.x()), float(p.y() - x3.y()), float(p.z() - x3.z())}});
    }
    h.release = float(release);
    REQUIRE(world.addHandle(h, nullptr).ok());
  }
  double angle() const {
    const auto& x = stateOf(world).particles.position;
    return dihedralAngle<double>(x[0].cast<double>(), x[1].cast<double>(), x[2].cast<double>(), x[3].cast<double>());
  }
  void run(double seconds) {
    for (int k = 0; k < int(std::lround(seconds * 60)); ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  }
};

}  // namespace

TEST_CASE("plasticity: below yield a bent hinge returns flat when released", "[physics][plasticity]") {
  Hinge h(0.8 * 10.0, 0.5, 0.7);  // 80% of kappa = 10 1/m
  h.run(0.6);
  CHECK(std::abs(h.angle()) == Approx(0.8 * 10.0 * h.height).epsilon(0.01));  // held
  h.run(2.0);
  CHECK(std::abs(h.angle()) * 180 / std::numbers::pi < 1.0);
  CHECK(h.world.measure(h.sheet).plasticStencils == 0);
}

TEST_CASE("plasticity: a hinge held at k_max > kappa keeps k_p = k_max - kappa", "[physics][plasticity]") {
  const double kappa = 10.0, kMax = 25.0;
  Hinge h(kMax, 0.5, 0.7);
  h.run(3.0);
  const double kp = std::abs(stateOf(h.world).stencils.plasticCurvature[0]);
  CHECK(kp == Approx(kMax - kappa).epsilon(0.02));
  // Released, the hinge settles at its plastic angle, not flat.
  CHECK(std::abs(h.angle()) / h.height == Approx(kMax - kappa).epsilon(0.02));
}

TEST_CASE("damage: never decreases and sets B_eff = B / (1 + gamma delta) on every stencil", "[physics][plasticity]") {
  const Scene scene = loadScene(test::scenePath("seed_fold.json"));
  World world;
  buildWorld(scene, world);
  const StencilStore& ss = stateOf(world).stencils;
  const double gamma = scene.sheet.material.weakening;
  std::vector<float> previous;
  double worst = 0;
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(world.step(scene.dt).ok());
    if (!previous.empty())
      for (size_t s = 0; s < ss.size(); ++s) REQUIRE(ss.damage[s] >= previous[s]);
    previous = ss.damage;
    for (size_t s = 0; s < ss.size(); ++s) {
      // compliance = (A0 + A1) / B_eff, base = (A0 + A1) / B: their ratio is B / B_eff.
      const double ratio = double(ss.compliance[s]) / double(ss.baseCompliance[s]);
      worst = std::max(worst, std::abs(ratio / (1.0 + gamma * double(ss.damage[s])) - 1.0));
    }
  }
  CHECK(*std::max_element(previous.begin(), previous.end()) > 0);  // the fold did damage
  CHECK(worst < 1e-6);
}

namespace {

// The seed experiment run to its end, then unloaded: boxes and gravity gone, the sheet
// relaxes (damped) to the shape its plastic fold gives it.
std::unique_ptr<World> foldedSheet(SheetId* id) {
  const Scene scene = loadScene(test::scenePath("seed_fold.json"));
  auto world = std::make_unique<World>();
  *id = test::runToEnd(scene, *world);
  stateOf(*world).boxes.clear();
  stateOf(*world).boxRecords.clear();
  REQUIRE(world->setGravity({0, 0, 0}).ok());
  SolverSettings relax = scene.solver;
  relax.damping = 10.0f;
  REQUIRE(world->setSolver(relax).ok());
  for (int k = 0; k < 180; ++k) REQUIRE(world->step(scene.dt).ok());
  REQUIRE(world->setSolver(scene.solver).ok());
  return world;
}

// The bending energy of the world's model (rest vectors, compliances) at positions
// R x + shift, evaluated in double: sum |v - F_m r_p|^2 / (2 alpha).
double modelEnergy(const World& world, const Eigen::Matrix3d& rot, const Vec3d& shift) {
  const WorldState& w = stateOf(world);
  const StencilStore& ss = w.stencils;
  double e = 0;
  for (size_t s = 0; s < ss.size(); ++s) {
    Vec3d x[4];
    for (int k = 0; k < 4; ++k) x[k] = rot * w.particles.position[ss.particles[s][k]].cast<double>() + shift;
    const Vec4f& K = ss.K[s];
    Vec3d c = bendingVector<double>({K[0], K[1], K[2], K[3]}, x[0], x[1], x[2], x[3]);
    const BisectorFrame<double> f =
        bisectorFrame<double>(x[0], x[1], x[2], x[3], double(ss.plasticCurvature[s]) * double(ss.hingeHeight[s]));
    const Vec3d r = ss.restVector[s].cast<double>();
    c -= r.x() * f.t + r.y() * f.m + r.z() * f.b;
    e += c.squaredNorm() / (2.0 * double(ss.compliance[s]));
  }
  return e;
}

void moveRigidly(World& world, const Eigen::Matrix3f& rot, const Vec3f& shift) {
  ParticleStore& ps = stateOf(world).particles;
  for (size_t i = 0; i < ps.size(); ++i) {
    ps.position[i] = rot * ps.position[i] + shift;
    ps.p(i) = ps.position[i];
    ps.velocity[i] = Vec3f::Zero();
  }
}

}  // namespace

TEST_CASE("plasticity: a folded sheet moved rigidly keeps its bending energy and its fold", "[physics][plasticity]") {
  SheetId id;
  auto world = foldedSheet(&id);
  const std::array<float, 4> diagonal = {0, 0, 0.2f, 0.2f};
  const double energy = world->measure(id).bendingEnergy;
  const double fold = world->foldAngleDeg(id, diagonal);
  REQUIRE(world->measure(id).plasticStencils > 0);
  REQUIRE(energy > 0);
  CHECK(modelEnergy(*world, Eigen::Matrix3d::Identity(), Vec3d::Zero()) == Approx(energy).epsilon(1e-9));
  for (const Vec3f& axis : {Vec3f(1, 0, 0), Vec3f(0.3f, 1, -0.5f), Vec3f(-1, 2, 3)}) {
    // The model itself, in double: invariant to 1e-9.
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(1.3, axis.cast<double>().normalized()).toRotationMatrix();
    CHECK(modelEnergy(*world, rot, Vec3d(0.4, 1.0, -0.2)) == Approx(energy).epsilon(1e-9));
    // The world's float32 state moved rigidly: the residual C is small next to v near
    // equilibrium, so storage rounding of the moved positions shows; 1e-4 relative.
    SheetId other;
    auto moved = foldedSheet(&other);
    moveRigidly(*moved, rot.cast<float>(), Vec3f(0.4f, 1.0f, -0.2f));
    CHECK(moved->measure(other).bendingEnergy == Approx(energy).epsilon(1e-4));
    // Left alone (no load: no gravity, no boxes, handles long released), it keeps its fold.
    for (int k = 0; k < 60; ++k) REQUIRE(moved->step(1.0f / 60.0f).ok());
    CHECK(moved->foldAngleDeg(other, diagonal) == Approx(fold).margin(1.0));
  }
}

TEST_CASE("plasticity: a folded sheet in free fall gains no angular momentum and does not spin", "[physics][plasticity]") {
  SheetId id;
  auto world = foldedSheet(&id);
  REQUIRE(world->setGravity({0, -9.81f, 0}).ok());  // nothing but gravity
  moveRigidly(*world, Eigen::AngleAxisf(0.7f, Vec3f(1, 1, 0).normalized()).toRotationMatrix(), Vec3f(0, 1, 0));
  for (int k = 0; k < 60; ++k) REQUIRE(world->step(1.0f / 60.0f).ok());
  const SheetMeasures m = world->measure(id);
  const double l = std::sqrt(double(m.angularMomentum.x) * m.angularMomentum.x + double(m.angularMomentum.y) * m.angularMomentum.y +
                             double(m.angularMomentum.z) * m.angularMomentum.z);
  // Moment of inertia about the centre of mass (an upper bound of the principal moments).
  const ParticleStore& ps = stateOf(*world).particles;
  double mass = 0, inertia = 0;
  Vec3d centre = Vec3d::Zero();
  for (size_t i = 0; i < ps.size(); ++i) mass += 1.0 / ps.inverseMass(i), centre += ps.position[i].cast<double>() / ps.inverseMass(i);
  centre /= mass;
  for (size_t i = 0; i < ps.size(); ++i) inertia += (ps.position[i].cast<double>() - centre).squaredNorm() / ps.inverseMass(i);
  // A spin of 0.01 rad/s would turn the sheet half a degree a second; a frame that is not the
  // bisector's spins it far faster (DESIGN 1.3).
  INFO("angular momentum " << l << " kg m^2/s, inertia " << inertia << " kg m^2");
  CHECK(l / inertia < 0.01);
}

TEST_CASE("plasticity: a curved rest mesh keeps its shape and does not drift or spin", "[physics][plasticity]") {
  // A quarter cylinder of radius 5 cm as the rest mesh, left alone without gravity.
  test::TempDir dir;
  std::string obj;
  const int nu = 9, nz = 5;
  for (int j = 0; j < nz; ++j)
    for (int i = 0; i < nu; ++i) {
      const double a = 1.5707963 * i / (nu - 1);
      obj += "v " + std::to_string(0.05 * std::sin(a)) + " " + std::to_string(0.05 * (1 - std::cos(a))) + " " +
             std::to_string(0.1 * j / (nz - 1)) + "\n";
    }
  for (int j = 0; j + 1 < nz; ++j)
    for (int i = 0; i + 1 < nu; ++i) {
      const int a = j * nu + i + 1, b = a + 1, d = a + nu, c = d + 1;
      obj += "f " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(b) + "\n";
      obj += "f " + std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
    }
  dir.write("curved.obj", obj);
  const auto file = dir.write("scene.json", R"({"duration": 2, "gravity": [0, 0, 0], "sheet": {"mesh": "curved.obj"}})");
  const Scene scene = loadScene(file);
  World world;
  const SheetId id = test::runToEnd(scene, world);
  std::vector<Vec3> rest(world.particleCount(id)), x(rest.size());
  REQUIRE(world.copyRestPositions(id, rest).ok());
  REQUIRE(world.copyPositions(id, x).ok());
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i)
    worst = std::max(worst, double(std::hypot(x[i].x - rest[i].x, x[i].y - rest[i].y, x[i].z - rest[i].z)));
  CHECK(worst < 1e-5);  // m
  CHECK(world.measure(id).bendingEnergy < 1e-12);
}
