// The host-facing API of issue 8: ids with generations, removal, unpin, targets, vertex
// buffers, snapshots, host threading and debug drawing.
#include <catch2/catch.hpp>

#include <atomic>
#include <thread>

#include <tbb/task_arena.h>

#include "crease/crease.hpp"
#include "crease/tbb_arena.hpp"
#include "engine/src/world_state.hpp"
#include "test_support.hpp"
#include "tools/scene.hpp"

using namespace crease;

namespace {

// The seed experiment part-way (handles, boxes, plasticity and damage all live).
std::unique_ptr<World> seedWorld(SheetId* id, int steps) {
  const Scene scene = loadScene(test::scenePath("seed_fold.json"));
  auto world = std::make_unique<World>();
  *id = buildWorld(scene, *world);
  for (int k = 0; k < steps; ++k) REQUIRE(world->step(scene.dt).ok());
  return world;
}

std::vector<std::byte> takeSnapshot(const World& world) {
  std::vector<std::byte> bytes(world.snapshotSize());
  REQUIRE(world.snapshot(bytes).ok());
  return bytes;
}

uint64_t hashAfter(World& world, int steps) {
  for (int k = 0; k < steps; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  return world.stateHash();
}

// A host job system for the callback adapter: two std::threads take alternate blocks.
struct TwoThreadJobs {
  static void run(void*, size_t count, size_t block, ParallelFor::Body body, void* context) {
    auto worker = [&](size_t first) {
      for (size_t b = first * block; b < count; b += 2 * block) body(context, b, std::min(count, b + block));
    };
    std::thread other(worker, 1);
    worker(0);
    other.join();
  }
};

}  // namespace

TEST_CASE("embedding: snapshot, 100 steps, restore, 100 steps give the same state hash", "[unit][embedding]") {
  SheetId id;
  auto world = seedWorld(&id, 60);  // the box is pressing: plastic state is changing
  const std::vector<std::byte> saved = takeSnapshot(*world);
  const uint64_t first = hashAfter(*world, 100);
  REQUIRE(world->restore(saved).ok());
  CHECK(hashAfter(*world, 100) == first);
  // A world built the same way, never stepped, continues the same from the snapshot.
  SheetId other;
  auto fresh = seedWorld(&other, 0);
  REQUIRE(fresh->restore(saved).ok());
  CHECK(fresh->time() == Approx(60.0 / 60.0));
  CHECK(hashAfter(*fresh, 100) == first);
  CHECK(fresh->measure(other).maxDamage == world->measure(id).maxDamage);
}

TEST_CASE("embedding: a corrupted, truncated or foreign snapshot is refused and changes nothing", "[unit][embedding]") {
  SheetId id;
  auto world = seedWorld(&id, 30);
  const std::vector<std::byte> saved = takeSnapshot(*world);
  hashAfter(*world, 10);
  const uint64_t before = world->stateHash();
  const double time = world->time();
  auto refused = [&](std::vector<std::byte> bytes, const std::string& why) {
    const Status s = world->restore(bytes);
    INFO(why << ": " << s.message);
    CHECK(s.code == StatusCode::kInvalidArgument);
    CHECK_FALSE(s.message.empty());
    CHECK(world->stateHash() == before);
    CHECK(world->time() == time);
  };
  std::vector<std::byte> flipped = saved;
  flipped[flipped.size() / 2] ^= std::byte{0x10};
  refused(flipped, "one flipped bit");
  refused(std::vector<std::byte>(saved.begin(), saved.end() - 1), "one byte short");
  refused(std::vector<std::byte>(saved.begin(), saved.begin() + 10), "shorter than the header");
  std::vector<std::byte> extra = saved;
  extra.push_back(std::byte{0});
  refused(extra, "a trailing byte");
  std::vector<std::byte> magic = saved;
  magic[0] = std::byte{'X'};
  refused(magic, "bad magic");
  std::vector<std::byte> version = saved;
  version[4] = std::byte{99};
  refused(version, "a future version");
  World hang;  // another world's snapshot
  buildWorld(loadScene(test::scenePath("hang.json")), hang);
  refused(takeSnapshot(hang), "a foreign world");
  std::vector<std::byte> small(saved.size() - 1);
  CHECK(world->snapshot(small).code == StatusCode::kInvalidArgument);
}

TEST_CASE("embedding: stale ids and bad arguments return their status and leave the world unchanged",
          "[unit][embedding]") {
  World world;
  SheetId a, b;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 8, {0, 0.5f, 0})), &a).ok());
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 6, {0.3f, 0.5f, 0})), &b).ok());
  BoxId box;
  REQUIRE(world.addBox({{-1, -0.1f, -1}, {1, 0, 1}, 0.5f, {}}, &box).ok());
  HandleId handle;
  HandleDesc hd;
  hd.sheet = b;
  hd.particles = {0};
  REQUIRE(world.addHandle(hd, &handle).ok());
  const uint32_t one[] = {1};
  REQUIRE(world.pin(a, one).ok());
  for (int k = 0; k < 5; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());

  const uint64_t hash = world.stateHash();
  auto unchanged = [&](Status s, StatusCode code) {
    INFO(s.message);
    CHECK(s.code == code);
    CHECK_FALSE(s.message.empty());
    CHECK(world.stateHash() == hash);
  };
  SolverSettings noIterations;
  noIterations.iterations = 0;
  unchanged(world.setSolver(noIterations), StatusCode::kInvalidArgument);
  for (float rho : {std::nanf(""), -0.1f, 1.0f}) {
    SolverSettings s;
    s.chebyshevRho = rho;
    unchanged(world.setSolver(s), StatusCode::kInvalidArgument);
  }
  unchanged(world.step(-1.0f), StatusCode::kInvalidArgument);
  unchanged(world.step(std::nanf("")), StatusCode::kInvalidArgument);
  unchanged(world.setThreads(-1), StatusCode::kInvalidArgument);
  unchanged(world.setGravity({0, INFINITY, 0}), StatusCode::kInvalidArgument);
  unchanged(world.addBox({{0, 0, 0}, {-1, 1, 1}, 0.5f, {}}, nullptr), StatusCode::kInvalidArgument);
  HandleDesc empty;
  empty.sheet = a;
  unchanged(world.addHandle(empty, nullptr), StatusCode::kInvalidArgument);
  SheetDesc degenerate;
  degenerate.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  degenerate.triangles = {{0, 1, 2}};
  unchanged(world.addSheet(degenerate, nullptr), StatusCode::kInvalidMesh);
  CHECK(world.info().particles == 64 + 36);
  const uint32_t outOfRange[] = {64};
  unchanged(world.pin(a, outOfRange), StatusCode::kInvalidArgument);
  unchanged(world.unpin(a, outOfRange), StatusCode::kInvalidArgument);
  unchanged(world.setBoxTarget(box, {std::nanf(""), 0, 0}, 1), StatusCode::kInvalidArgument);
  unchanged(world.setBoxTarget(box, {0, 0, 0}, -1), StatusCode::kInvalidArgument);
  unchanged(world.setHandleTarget(handle, {0, 0, INFINITY}, 1), StatusCode::kInvalidArgument);
  unchanged(world.setParallelFor({}, 2), StatusCode::kInvalidArgument);
  std::vector<float> vertices(64 * 6);
  unchanged(world.copyVertices(a, vertices, 6, 0, 2), StatusCode::kInvalidArgument);  // overlapping
  unchanged(world.copyVertices(a, std::span(vertices).first(10), 6, 0, 3), StatusCode::kInvalidArgument);

  // Removal makes every id of the removed entity stale, and only that one.
  REQUIRE(world.removeSheet(b).ok());  // takes its handle with it
  REQUIRE(world.removeBox(box).ok());
  const uint64_t afterRemoval = world.stateHash();
  std::vector<Vec3> positions(64);
  CHECK(world.removeSheet(b).code == StatusCode::kStaleId);
  CHECK(world.pin(b, one).code == StatusCode::kStaleId);
  CHECK(world.unpin(b, one).code == StatusCode::kStaleId);
  CHECK(world.copyPositions(b, positions).code == StatusCode::kStaleId);
  CHECK(world.copyVertices(b, vertices, 6, 0, 3).code == StatusCode::kStaleId);
  CHECK(world.removeHandle(handle).code == StatusCode::kStaleId);
  CHECK(world.setHandleTarget(handle, {}, 1).code == StatusCode::kStaleId);
  CHECK(world.removeBox(box).code == StatusCode::kStaleId);
  CHECK(world.setBoxTarget(box, {}, 1).code == StatusCode::kStaleId);
  CHECK(world.stateHash() == afterRemoval);
  CHECK(world.copyPositions(a, positions).ok());
  CHECK(world.info().particles == 64);

  // A new sheet may reuse the slot, under a new generation: the old id stays stale.
  SheetId c;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 4, {0.3f, 0.5f, 0})), &c).ok());
  CHECK(c.index == b.index);
  CHECK(c.generation != b.generation);
  CHECK(world.particleCount(b) == 0);
  CHECK(world.particleCount(c) == 16);
  for (int k = 0; k < 5; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  CHECK(world.measure(a).finite);
  CHECK(world.measure(c).finite);
}

TEST_CASE("embedding: a world from a description checks every setting", "[unit][embedding]") {
  std::unique_ptr<World> world;
  WorldDesc desc;
  desc.solver.substeps = 0;
  const Status bad = World::create(desc, &world);
  CHECK(bad.code == StatusCode::kInvalidArgument);
  CHECK(bad.message.find("substeps") != std::string::npos);
  CHECK_FALSE(world);
  desc = {};
  desc.threads = 2;
  desc.gravity = {0, -1.62f, 0};  // the moon
  REQUIRE(World::create(desc, &world).ok());
  CHECK(world->info().threads == 2);
  SheetId id;
  REQUIRE(world->addSheet(test::gridSheet(test::squareGrid(0.1f, 4, {0, 1, 0})), &id).ok());
  REQUIRE(world->step(1.0f).ok());  // one substep: the drop is g dt^2 exactly
  std::vector<Vec3> x(16);
  REQUIRE(world->copyPositions(id, x).ok());
  CHECK(x[5].y == Approx(1.0f - 1.62f));
}

TEST_CASE("embedding: removing a sheet leaves the others where they were", "[unit][embedding]") {
  World world;
  SheetId a, b;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 8, {0, 0.5f, 0})), &a).ok());
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 8, {0.3f, 0.5f, 0})), &b).ok());
  const uint32_t corner[] = {0};
  REQUIRE(world.pin(b, corner).ok());
  for (int k = 0; k < 20; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  std::vector<Vec3> before(64), after(64);
  REQUIRE(world.copyPositions(b, before).ok());
  REQUIRE(world.removeSheet(a).ok());
  REQUIRE(world.copyPositions(b, after).ok());
  for (int k = 0; k < 64; ++k) CHECK((after[k].x == before[k].x && after[k].y == before[k].y && after[k].z == before[k].z));
  for (int k = 0; k < 20; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  REQUIRE(world.copyPositions(b, after).ok());
  CHECK(after[0].y == 0.5f);  // still pinned
  // It moves as it does in a world that never had the other sheet (the constraint order
  // differs after the rebake, so not to the bit).
  World alone;
  SheetId c;
  REQUIRE(alone.addSheet(test::gridSheet(test::squareGrid(0.1f, 8, {0.3f, 0.5f, 0})), &c).ok());
  REQUIRE(alone.pin(c, corner).ok());
  for (int k = 0; k < 40; ++k) REQUIRE(alone.step(1.0f / 60.0f).ok());
  std::vector<Vec3> reference(64);
  REQUIRE(alone.copyPositions(c, reference).ok());
  double worst = 0;
  for (int k = 0; k < 64; ++k)
    worst = std::max(worst, double(std::hypot(after[k].x - reference[k].x, after[k].y - reference[k].y,
                                              after[k].z - reference[k].z)));
  CHECK(worst < 1e-3);  // m, on a 0.1 m sheet
  CHECK(world.measure(b).maxEdgeStrain == Approx(alone.measure(c).maxEdgeStrain).epsilon(0.1));
}

TEST_CASE("embedding: unpin gives a particle back its own mass, and targets move boxes and handles",
          "[unit][embedding]") {
  World world;
  SheetId id;
  REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(0.1f, 8, {0, 0.5f, 0})), &id).ok());
  const float mass = stateOf(world).particles.inverseMass(9);
  const uint32_t inner[] = {9};
  REQUIRE(world.pin(id, inner).ok());
  CHECK(stateOf(world).particles.inverseMass(9) == 0.0f);
  REQUIRE(world.unpin(id, inner).ok());
  CHECK(stateOf(world).particles.inverseMass(9) == mass);  // the same bits
  CHECK(stateOf(world).pinned[9] == 0);

  BoxId box;
  REQUIRE(world.addBox({{-1, -0.2f, -1}, {1, -0.1f, 1}, 0.5f, {}}, &box).ok());
  REQUIRE(world.setBoxTarget(box, {0, -0.1f, 0}, 0.5f).ok());  // from where it was added
  HandleId handle;
  HandleDesc hd;
  hd.sheet = id;
  hd.particles = {0};
  REQUIRE(world.addHandle(hd, &handle).ok());
  REQUIRE(world.setHandleTarget(handle, {0, 0.1f, 0}, 0.25f).ok());
  for (int k = 0; k < 15; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());  // 0.25 s
  std::vector<Vec3> x(64);
  REQUIRE(world.copyPositions(id, x).ok());
  CHECK(x[0].y == Approx(0.6f));
  CHECK(stateOf(world).boxes[0].min.y() == Approx(-0.25f));  // half way
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(1.0f / 60.0f).ok());
  CHECK(stateOf(world).boxes[0].min.y() == Approx(-0.3f));
  CHECK(stateOf(world).boxes[0].max.y() == Approx(-0.2f));
  REQUIRE(world.removeHandle(handle).ok());
  CHECK(stateOf(world).particles.inverseMass(0) > 0);  // free again
}

TEST_CASE("embedding: the host's arena and a host job system give the built-in scheduler's bits", "[unit][embedding]") {
  // 128 x 128: big enough that every sweep runs in parallel.
  auto run = [](auto setUp) {
    World world;
    SheetId id;
    REQUIRE(world.addSheet(test::gridSheet(test::squareGrid(1.0f, 128, {0, 1, 0})), &id).ok());
    const uint32_t corners[] = {0, 127};
    REQUIRE(world.pin(id, corners).ok());
    setUp(world);
    return hashAfter(world, 10);
  };
  const uint64_t serial = run([](World& w) { REQUIRE(w.setThreads(1).ok()); });
  const uint64_t own = run([](World& w) { REQUIRE(w.setThreads(2).ok()); });
  tbb::task_arena arena(2);
  const uint64_t hosted = run([&](World& w) {
    REQUIRE(setTaskArena(w, arena).ok());
    CHECK(w.info().threads == 2);
  });
  std::atomic<int> calls{0};
  struct Counting {
    static void run(void* host, size_t count, size_t block, ParallelFor::Body body, void* context) {
      ++*static_cast<std::atomic<int>*>(host);
      TwoThreadJobs::run(nullptr, count, block, body, context);
    }
  };
  const uint64_t jobs = run([&](World& w) { REQUIRE(w.setParallelFor({&Counting::run, &calls}, 2).ok()); });
  CHECK(own == serial);
  CHECK(hosted == serial);
  CHECK(jobs == serial);
  CHECK(calls > 0);  // the host's job system did the work
}

TEST_CASE("embedding: vertex buffers, profile counters and debug drawing", "[unit][embedding]") {
  SheetId id;
  auto world = seedWorld(&id, 90);
  const size_t n = world->particleCount(id);
  // Interleaved: 2 floats of something else, position, a float, normal (stride 9).
  std::vector<float> vertices(n * 9, -7.0f);
  REQUIRE(world->copyVertices(id, vertices, 9, 2, 6).ok());
  std::vector<Vec3> x(n);
  REQUIRE(world->copyPositions(id, x).ok());
  for (size_t k = 0; k < n; ++k) {
    const float* v = &vertices[k * 9];
    CHECK((v[2] == x[k].x && v[3] == x[k].y && v[4] == x[k].z));
    CHECK(std::hypot(v[6], v[7], v[8]) == Approx(1.0f).epsilon(1e-5));
    CHECK((v[0] == -7.0f && v[1] == -7.0f && v[5] == -7.0f));  // untouched
  }
  const StepProfile p = world->lastStepProfile();
  CHECK(p.plasticEvents >= 0);
  const WorldInfo info = world->info();
  size_t coloured = 0;
  for (uint32_t c : info.stretchColourSizes) coloured += c;
  CHECK(coloured == info.edges);

  struct Tally {
    size_t lines = 0, points = 0, red = 0, blue = 0;
  } tally;
  DebugDraw draw;
  draw.context = &tally;
  draw.line = [](void* c, Vec3, Vec3, uint32_t rgba) {
    auto& t = *static_cast<Tally*>(c);
    ++t.lines;
    t.red += rgba == 0xff0000ffu;
    t.blue += rgba == 0x3050ffffu;
  };
  draw.point = [](void* c, Vec3, uint32_t) { ++static_cast<Tally*>(c)->points; };
  draw.flags = kDrawConstraintColours;
  world->debugDraw(draw);
  CHECK(tally.lines == info.edges);
  tally = {};
  draw.flags = kDrawBoxes;
  world->debugDraw(draw);
  CHECK(tally.lines == 12 * stateOf(*world).boxes.size());
  tally = {};
  draw.flags = kDrawCreases | kDrawDamage | kDrawPins;
  world->debugDraw(draw);
  CHECK(tally.blue == size_t(world->measure(id).plasticStencils));
  CHECK(tally.red >= 1);  // the most damaged hinge is pure red
  CHECK(tally.points > 0);  // the handles' particles
}
