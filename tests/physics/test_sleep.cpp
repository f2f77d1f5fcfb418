// Sleeping: a sheet at rest stops exactly, costs a check, and wakes when something reaches it.
#include <catch2/catch.hpp>
#include <cstring>

#include "crease/world.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {

// The hang scene, settled longer (10 s at damping 3), meeting the boxes a test adds.
Scene hanging() {
  return loadScene(test::scenePath("hang.json"), {"duration=10", R"(sheet.systems=["stretch","bend","box_collision"])"});
}

}  // namespace

TEST_CASE("sleep: a hanging sheet falls asleep within 3 s of settling and is then exactly still", "[physics][sleep]") {
  const Scene scene = hanging();
  World world;
  const SheetId id = buildWorld(scene, world);
  double settled = -1, asleep = -1;  // s: the last step faster than 1 mm/s, the first asleep
  for (int64_t k = 0; k < scene.steps && asleep < 0; ++k) {
    REQUIRE(world.step(scene.dt).ok());
    const SheetMeasures m = world.measure(id);
    if (m.maxSpeed >= 1e-3) settled = world.time();
    if (m.asleep) asleep = world.time();
  }
  INFO("settled at " << settled << " s, asleep at " << asleep << " s");
  REQUIRE(asleep > 0);
  CHECK(asleep - settled <= 3.0);
  // Asleep: the step leaves every bit where it was and does no solver work.
  const uint64_t hash = world.stateHash();
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(scene.dt).ok());
  CHECK(world.stateHash() == hash);
  CHECK(world.measure(id).maxSpeed == 0.0);
  const StepProfile p = world.lastStepProfile();
  CHECK(p.predictMs == 0.0);
  CHECK(p.solveMs == 0.0);
  CHECK(p.boxCollisionPasses == 0);
  // Settings set again unchanged (a host may every frame) leave it asleep; wake() wakes it.
  REQUIRE(world.setGravity(scene.gravity).ok());
  REQUIRE(world.setSolver(scene.solver).ok());
  CHECK(world.measure(id).asleep);
  REQUIRE(world.wake(id).ok());
  CHECK_FALSE(world.measure(id).asleep);
  CHECK(world.wake(SheetId{9, 9}).code == StatusCode::kStaleId);
}

TEST_CASE("sleep: a box arriving wakes the sheet it reaches, and one far away does not", "[physics][sleep]") {
  const Scene scene = hanging();
  World world;
  const SheetId id = buildWorld(scene, world);
  for (int64_t k = 0; k < scene.steps && !world.measure(id).asleep; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).asleep);
  // The sheet hangs in the plane z = 0.2 below its pins, x in [0, 0.2], y in [0.3, 0.5].
  BoxId far, near;
  REQUIRE(world.addBox({{2, 0.3f, 0}, {2.1f, 0.4f, 0.1f}, 0.5f, {}}, &far).ok());  // adding wakes everything
  for (int k = 0; k < 120 && !world.measure(id).asleep; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).asleep);
  REQUIRE(world.setBoxTarget(far, {0, 1, 0}, 0.5f).ok());  // moves, far from it
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(scene.dt).ok());
  CHECK(world.measure(id).asleep);
  // A box pushed in from the side, into the sheet's plane.
  REQUIRE(world.addBox({{0.05f, 0.35f, -0.2f}, {0.15f, 0.45f, -0.1f}, 0.5f, {}}, &near).ok());
  for (int k = 0; k < 120 && !world.measure(id).asleep; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).asleep);
  std::vector<Vec3> before(world.particleCount(id)), after(before.size());
  REQUIRE(world.copyPositions(id, before).ok());
  REQUIRE(world.setBoxTarget(near, {0, 0, 0.35f}, 0.5f).ok());
  for (int k = 0; k < 30; ++k) REQUIRE(world.step(scene.dt).ok());
  CHECK_FALSE(world.measure(id).asleep);
  REQUIRE(world.copyPositions(id, after).ok());
  double pushed = 0;
  for (size_t i = 0; i < after.size(); ++i) pushed = std::max(pushed, double(after[i].z - before[i].z));
  CHECK(pushed > 0.02);  // the box carried the sheet on
}

TEST_CASE("sleep: what the scenes measure moves by at most 0.5%, and the bits are the same at any thread count",
          "[physics][sleep]") {
  const auto drop = [](const char* sleep, int threads) {
    return test::runSceneFile("cantilever.json", {R"(solver={"damping":2})", "duration=8", std::string("sheet.sleep=") + sleep},
                              threads);
  };
  const Metrics on = drop("true", 1), off = drop("false", 1), two = drop("true", 2);
  REQUIRE(on.sleepingSheets == 1);  // it did sleep
  CHECK(on.asleepSteps > 60);
  CHECK(off.asleepSteps == 0);
  CHECK(on.maxDrop == Approx(off.maxDrop).epsilon(0.005));
  CHECK(two.stateHash == on.stateHash);
  const Metrics seedOn = test::runSceneFile("seed_fold.json", {"duration=6"});
  const Metrics seedOff = test::runSceneFile("seed_fold.json", {"duration=6", "sheet.sleep=false"});
  REQUIRE(seedOn.foldAngleDeg);
  CHECK(*seedOn.foldAngleDeg == Approx(*seedOff.foldAngleDeg).epsilon(0.005));
}

TEST_CASE("sleep: a snapshot carries it, and the restored world sleeps on bit for bit", "[physics][sleep]") {
  const Scene scene = loadScene(test::scenePath("cantilever.json"), {R"(solver={"damping":2})"});
  World world;
  const SheetId id = buildWorld(scene, world);
  for (int k = 0; k < 400; ++k) REQUIRE(world.step(scene.dt).ok());
  REQUIRE(world.measure(id).asleep);
  std::vector<std::byte> saved(world.snapshotSize());
  REQUIRE(world.snapshot(saved).ok());
  World fresh;
  const SheetId other = buildWorld(scene, fresh);
  REQUIRE(fresh.restore(saved).ok());
  CHECK(fresh.measure(other).asleep);
  for (int k = 0; k < 10; ++k) {
    REQUIRE(fresh.step(scene.dt).ok());
    REQUIRE(world.step(scene.dt).ok());
  }
  CHECK(fresh.stateHash() == world.stateHash());
}

TEST_CASE("sleep: a sheet asleep beside an awake one stays still, and the awake one moves as if alone",
          "[physics][sleep]") {
  // A rests on a box and falls asleep; B (sleep off) hangs by one edge a metre away and swings.
  SheetDesc a = test::gridSheet(test::squareGrid(0.2f, 9, {0, 5e-5f, 0}), kSystemStretch | kSystemBend | kSystemBoxCollision);
  SheetDesc b = test::gridSheet(test::squareGrid(0.2f, 9, {1, 0.5f, 0}), kSystemStretch | kSystemBend | kSystemBoxCollision);
  b.sleep = false;
  const std::vector<uint32_t> edge = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  const auto same = [](const std::vector<Vec3>& x, const std::vector<Vec3>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(Vec3)) == 0;
  };
  const auto swing = [&](bool withA, int threads) {
    World world;
    REQUIRE(world.setThreads(threads).ok());
    SheetId ida{}, idb;
    if (withA) REQUIRE(world.addSheet(a, &ida).ok());
    REQUIRE(world.addSheet(b, &idb).ok());
    REQUIRE(world.pin(idb, edge).ok());
    REQUIRE(world.addBox({{-0.1f, -0.1f, -0.1f}, {0.3f, 0, 0.3f}, 0.5f, {}}, nullptr).ok());
    std::vector<Vec3> still;
    for (int k = 0; k < 180; ++k) {
      REQUIRE(world.step(1.0f / 60.0f).ok());
      if (!withA || !world.measure(ida).asleep) continue;
      std::vector<Vec3> now(world.particleCount(ida));
      REQUIRE(world.copyPositions(ida, now).ok());
      if (still.empty()) still = now;
      REQUIRE(same(now, still));  // asleep: not a bit moves
    }
    if (withA) CHECK(!still.empty());  // it did fall asleep
    CHECK(world.measure(idb).maxSpeed > 0.01);  // still swinging
    std::vector<Vec3> out(world.particleCount(idb));
    REQUIRE(world.copyPositions(idb, out).ok());
    return out;
  };
  const std::vector<Vec3> alone = swing(false, 1);
  CHECK(same(swing(true, 1), alone));
  CHECK(same(swing(true, 2), alone));
}
