// The World's API across several sheets and late changes: cases a review found.
#include <catch2/catch.hpp>
#include <map>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

SheetDesc gridSheet(int n, Vec3 origin, uint32_t systems) { return test::gridSheet(test::squareGrid(0.1f, n, origin), systems); }

}  // namespace

TEST_CASE("world: an elastic sheet beside a plastic sheet without bending steps safely", "[unit][world]") {
  for (bool plasticFirst : {false, true}) {
    World world;
    const SheetDesc elastic = gridSheet(6, {0, 0, 0}, kSystemStretch | kSystemBend);
    const SheetDesc plastic = gridSheet(6, {1, 0, 0}, kSystemStretch | kSystemPlasticity | kSystemDamage);
    SheetId a, b;
    REQUIRE(world.addSheet(plasticFirst ? plastic : elastic, &a).ok());
    REQUIRE(world.addSheet(plasticFirst ? elastic : plastic, &b).ok());
    for (int k = 0; k < 10; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
    CHECK(world.measure(a).finite);
    CHECK(world.measure(b).finite);
  }
}

TEST_CASE("world: a handle added after the first step follows its keys exactly", "[unit][world]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(gridSheet(6, {0, 1, 0}, kSystemStretch | kSystemBend), &id).ok());
  const uint32_t corner = 0;
  REQUIRE(world.pin(id, std::span<const uint32_t>(&corner, 1)).ok());  // tethers tie every particle to it
  REQUIRE(world.step(1.0f / 60.0f).ok());
  HandleDesc h;
  h.sheet = id;
  h.particles = {35};  // the far corner
  h.offsetsFromRest = true;
  h.keys = {{0.0f, {0, 0, 0}}, {10.0f, {0, 0, 0}}};  // held at its rest position
  REQUIRE(world.addHandle(h, nullptr).ok());
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<Vec3> x(36), rest(36);
  REQUIRE(world.copyPositions(id, x).ok());
  REQUIRE(world.copyRestPositions(id, rest).ok());
  CHECK(x[35].x == rest[35].x);
  CHECK(x[35].y == rest[35].y);
  CHECK(x[35].z == rest[35].z);
}

TEST_CASE("world: bad arguments leave the world unchanged", "[unit][world]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(gridSheet(5, {0, 0, 0}, kSystemStretch | kSystemBend), &id).ok());
  const uint64_t before = world.stateHash();
  const WorldInfo info = world.info();
  const uint32_t outOfRange[2] = {3, 99};
  CHECK(world.pin(id, outOfRange).code == StatusCode::kInvalidArgument);
  CHECK(world.pin(SheetId{7, 0}, outOfRange).code == StatusCode::kStaleId);
  HandleDesc h;
  h.sheet = id;
  h.particles = {1, 1};
  CHECK_FALSE(world.addHandle(h, nullptr).ok());
  BoxDesc b;
  b.min = {1, 1, 1}, b.max = {0, 0, 0};
  CHECK_FALSE(world.addBox(b, nullptr).ok());
  SheetDesc broken = gridSheet(5, {0, 0, 0}, kSystemStretch);
  broken.triangles.push_back({0, 1, 99});
  CHECK(world.addSheet(broken, nullptr).code == StatusCode::kInvalidMesh);
  CHECK_FALSE(world.step(-1.0f).ok());
  CHECK(world.stateHash() == before);
  CHECK(world.info().particles == info.particles);
  CHECK(world.info().edges == info.edges);
  CHECK(stateOf(world).particles.inverseMass(3) > 0);  // the half-valid pin list pinned nothing
}

TEST_CASE("world: a badly ordered mesh is renumbered for locality and the API keeps the caller's numbering",
          "[unit][world][locality]") {
  GridDesc g;
  g.sizeX = g.sizeZ = 0.2f, g.resolutionX = g.resolutionZ = 32, g.origin = {0, 1, 0};
  GridMesh m;
  REQUIRE(makeGrid(g, &m).ok());
  // The same sheet with its vertices in a scrambled order: vertex perm[k] of the grid is
  // vertex k of the scrambled mesh.
  const uint32_t n = uint32_t(m.positions.size());
  std::vector<uint32_t> perm(n), inverse(n);
  for (uint32_t k = 0; k < n; ++k) perm[k] = (k * 7919u) % n;  // 7919 is prime, n = 1024: a bijection
  for (uint32_t k = 0; k < n; ++k) inverse[perm[k]] = k;
  SheetDesc ordered, scrambled;
  ordered.positions = m.positions;
  ordered.triangles = m.triangles;
  for (uint32_t k = 0; k < n; ++k) scrambled.positions.push_back(m.positions[perm[k]]);
  for (const auto& t : m.triangles) scrambled.triangles.push_back({inverse[t[0]], inverse[t[1]], inverse[t[2]]});

  World a, b;
  SheetId ia, ib;
  REQUIRE(a.addSheet(ordered, &ia).ok());
  REQUIRE(b.addSheet(scrambled, &ib).ok());
  CHECK(stateOf(a).sheets[0].originalOf.empty());     // a grid's rows are already local
  CHECK_FALSE(stateOf(b).sheets[0].originalOf.empty()); // the scrambled order is not
  const uint32_t pinsA[2] = {0, 31}, pinsB[2] = {inverse[0], inverse[31]};
  REQUIRE(a.pin(ia, pinsA).ok());
  REQUIRE(b.pin(ib, pinsB).ok());
  SolverSettings converged;  // so the motion does not depend on the constraint order
  converged.iterations = 100;
  converged.substeps = 4;
  REQUIRE(a.setSolver(converged).ok());
  REQUIRE(b.setSolver(converged).ok());
  REQUIRE(a.bake().ok());
  REQUIRE(b.bake().ok());
  REQUIRE(a.info().stretchColours > 0);
  CHECK(b.info().stretchColours <= a.info().stretchColours);
  CHECK(b.info().bendColours <= a.info().bendColours + 1);
  for (int k = 0; k < 20; ++k) {
    REQUIRE(a.step(1.0f / 60.0f).ok());
    REQUIRE(b.step(1.0f / 60.0f).ok());
  }
  std::vector<Vec3> xa(n), xb(n);
  REQUIRE(a.copyPositions(ia, xa).ok());
  REQUIRE(b.copyPositions(ib, xb).ok());
  double worst = 0;
  for (uint32_t k = 0; k < n; ++k) {
    const Vec3& p = xb[k];
    const Vec3& q = xa[perm[k]];
    worst = std::max(worst, double(std::hypot(p.x - q.x, p.y - q.y, p.z - q.z)));
  }
  CHECK(worst < 1e-3);  // m: the same motion (constraint order differs, so not the same bits)
  CHECK(xb[inverse[0]].y == 1.0f);  // the pinned corner, in the caller's numbering
  std::vector<std::array<uint32_t, 3>> tris(b.triangleCount(ib));
  REQUIRE(b.copyTriangles(ib, tris).ok());
  CHECK(tris == scrambled.triangles);
  std::vector<Vec3> rest(n);
  REQUIRE(b.copyRestPositions(ib, rest).ok());
  for (uint32_t k = 0; k < n; ++k) CHECK(rest[k].x == scrambled.positions[k].x);
  // measure() names its most strained edge in the caller's numbering too.
  const auto strainOf = [&](uint32_t i, uint32_t j) {
    const auto length = [](const Vec3& p, const Vec3& q) { return std::hypot(double(p.x) - q.x, double(p.y) - q.y, double(p.z) - q.z); };
    return length(xb[i], xb[j]) / length(rest[i], rest[j]) - 1.0;
  };
  double most = 0;
  for (const auto& t : scrambled.triangles)
    for (int k = 0; k < 3; ++k) most = std::max(most, std::abs(strainOf(t[k], t[(k + 1) % 3])));
  const SheetMeasures measured = b.measure(ib);
  const auto [e0, e1] = measured.mostStrainedEdge;
  INFO("most strained edge " << e0 << "-" << e1 << ": " << measured.mostStrainedEdgeStrain << ", max " << most);
  REQUIRE(most > 1e-5);  // the sheet hangs: some edge is strained
  CHECK(measured.maxEdgeStrain == Approx(most).epsilon(1e-3));
  CHECK(std::abs(measured.mostStrainedEdgeStrain) == Approx(measured.maxEdgeStrain));
  CHECK(strainOf(e0, e1) == Approx(measured.mostStrainedEdgeStrain).epsilon(1e-3));
}

TEST_CASE("world: a non-finite step sets the health flag, later steps are refused, a restore clears it",
          "[unit][world]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(gridSheet(6, {0, 1, 0}, kSystemStretch | kSystemBend), &id).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<std::byte> good(world.snapshotSize());
  REQUIRE(world.snapshot(good).ok());
  const double t = world.time();
  const Status s = world.step(1e30f);  // a valid time step whose motion overflows float32
  CHECK(s.code == StatusCode::kNonFinite);
  CHECK_THAT(s.message, Catch::Matchers::Contains("of sheet 0 became non-finite"));
  WorldHealth h = world.health();
  CHECK(h.nonFinite);
  CHECK(h.nonFiniteParticles == 36);
  CHECK(h.refusedSteps == 0);
  const double stoppedAt = world.time();
  CHECK(world.step(1.0f / 60.0f).code == StatusCode::kNonFinite);  // not silently continued
  CHECK(world.step(1.0f / 60.0f).code == StatusCode::kNonFinite);
  CHECK(world.time() == stoppedAt);
  CHECK(world.health().refusedSteps == 2);
  REQUIRE(world.restore(good).ok());
  CHECK(world.time() == t);
  CHECK_FALSE(world.health().nonFinite);
  CHECK(world.step(1.0f / 60.0f).ok());
  CHECK(world.measure(id).finite);
}

TEST_CASE("world: a mass scale multiplies a particle's lumped mass, and unpin gives it back", "[unit][world]") {
  // A free sheet falls as one body: its kinetic energy is M g^2 t^2 / 2, so it scales with M.
  const auto fallingEnergy = [](const std::vector<float>& scale) {
    World world;
    SheetDesc desc = gridSheet(5, {0, 1, 0}, kSystemStretch | kSystemBend);
    desc.massScale = scale;
    SheetId id;
    REQUIRE(world.addSheet(desc, &id).ok());
    for (int k = 0; k < 3; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
    return world.measure(id).kineticEnergy;
  };
  // Lumped masses of a 5 x 5 regular grid, in units of a sixth of a cell's area: a corner
  // whose cell diagonal passes through it has 2 sixths; the sheet has 6 per cell, 16 cells.
  std::vector<float> heavy(25, 1.0f);
  heavy[0] = 1000.0f;
  const double plain = fallingEnergy({});
  CHECK(fallingEnergy(heavy) / plain == Approx((96.0 + 999.0 * 2.0) / 96.0).epsilon(1e-4));
  CHECK(fallingEnergy(std::vector<float>(25, 1.0f)) == plain);  // factors of 1 change no bit

  World world;
  SheetDesc desc = gridSheet(5, {0, 1, 0}, kSystemStretch | kSystemBend);
  desc.massScale = heavy;
  SheetId id;
  REQUIRE(world.addSheet(desc, &id).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  const float own = stateOf(world).particles.inverseMass(0);  // a grid keeps its order: slot 0
  const uint32_t corner = 0;
  REQUIRE(world.pin(id, std::span<const uint32_t>(&corner, 1)).ok());
  REQUIRE(world.step(1.0f / 60.0f).ok());
  CHECK(stateOf(world).particles.inverseMass(0) == 0.0f);
  REQUIRE(world.unpin(id, std::span<const uint32_t>(&corner, 1)).ok());
  CHECK(stateOf(world).particles.inverseMass(0) == own);
  CHECK(stateOf(world).particles.inverseMass(1) > 400 * own);
}

TEST_CASE("world: a hinge beside a pinned triangle bends at half the compliance, and unpinning restores it",
          "[unit][world][bending]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 5)), &id).ok());
  const WorldState& w = stateOf(world);
  // Compliance by stencil (the bake may reorder the store).
  auto byStencil = [&] {
    std::map<std::array<uint32_t, 4>, float> out;
    for (size_t s = 0; s < w.stencils.size(); ++s) out[w.stencils.particles[s]] = w.stencils.compliance[s];
    return out;
  };
  REQUIRE(world.step(1e-3f).ok());
  const auto free = byStencil();
  std::vector<uint32_t> twoRows(10);
  for (uint32_t i = 0; i < 10; ++i) twoRows[i] = i;  // rows z = 0 and z = 2.5 cm: a clamp
  REQUIRE(world.pin(id, twoRows).ok());
  REQUIRE(world.step(1e-3f).ok());
  int clamped = 0;
  for (const auto& [q, compliance] : byStencil()) {
    const bool wingPinned = w.pinned[q[0]] && w.pinned[q[1]] && (w.pinned[q[2]] || w.pinned[q[3]]);
    clamped += wingPinned && !(w.pinned[q[2]] && w.pinned[q[3]]);
    CHECK(compliance == (wingPinned ? 0.5f : 1.0f) * free.at(q));
  }
  CHECK(clamped == 4);  // the row at 2.5 cm: four edges, each between a pinned and a free triangle
  REQUIRE(world.unpin(id, twoRows).ok());
  REQUIRE(world.step(1e-3f).ok());
  CHECK(byStencil() == free);
}

TEST_CASE("world: ids compare and say whether they are valid, stale queries say so, and a world moves",
          "[unit][world]") {
  World world;
  SheetId a, b;
  REQUIRE(world.addSheet(gridSheet(6, {0, 1, 0}, kSystemStretch | kSystemBend | kSystemBoxCollision), &a).ok());
  REQUIRE(world.addSheet(gridSheet(6, {1, 1, 0}, kSystemStretch | kSystemBend), &b).ok());
  CHECK(a == a);
  CHECK_FALSE(a == b);
  CHECK(world.isValid(a));
  CHECK_FALSE(world.isValid(SheetId{}));
  BoxId box;
  HandleId handle;
  ColliderId collider;
  REQUIRE(world.addBox({{-1, -0.1f, -1}, {1, 0, 1}, 0.5f, {}}, &box).ok());
  HandleDesc h;
  h.sheet = b;
  h.particles = {0};
  REQUIRE(world.addHandle(h, &handle).ok());
  ColliderDesc plane;
  plane.shape = ColliderShape::kPlane;
  plane.normal = {0, 1, 0};
  REQUIRE(world.addCollider(plane, &collider).ok());
  CHECK((world.isValid(box) && world.isValid(handle) && world.isValid(collider)));
  REQUIRE(world.removeSheet(b).ok());  // its handle goes with it
  REQUIRE(world.removeBox(box).ok());
  REQUIRE(world.removeCollider(collider).ok());
  CHECK_FALSE(world.isValid(b));
  CHECK_FALSE(world.isValid(handle));
  CHECK_FALSE(world.isValid(box));
  CHECK_FALSE(world.isValid(collider));
  // Queries on the stale sheet give what no sheet gives.
  const SheetMeasures m = world.measure(b);
  CHECK_FALSE(m.finite);
  CHECK(std::isnan(m.maxEdgeStrain));
  CHECK(std::isnan(m.penetration));
  CHECK(world.selfIntersections(b) == -1);
  CHECK(std::isnan(world.foldAngleDeg(b, {0, 0, 1, 1})));
  CHECK(world.particleCount(b) == 0);
  // A moved world is the same world.
  REQUIRE(world.step(1.0f / 60).ok());
  const uint64_t hash = world.stateHash();
  World moved(std::move(world));
  CHECK(moved.stateHash() == hash);
  CHECK(moved.isValid(a));
  World assigned;
  assigned = std::move(moved);
  REQUIRE(assigned.step(1.0f / 60).ok());
  CHECK(assigned.measure(a).finite);
}
