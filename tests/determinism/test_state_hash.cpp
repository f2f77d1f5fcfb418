// Determinism (DESIGN 2): the same scene gives bit-identical results on every run and
// at any thread count.
#include <catch2/catch.hpp>

#include <cmath>

#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("determinism: the same scene run twice gives the same state_hash", "[determinism]") {
  for (const char* scene : {"hang.json", "drape.json", "cantilever.json", "seed_fold.json"}) {
    INFO(scene);
    const Metrics a = test::runSceneFile(scene, {"duration=0.5"});
    const Metrics b = test::runSceneFile(scene, {"duration=0.5"});
    CHECK(a.stateHash == b.stateHash);
  }
}

TEST_CASE("determinism: state_hash is identical at 1, 2, 3 and 8 threads", "[determinism]") {
  // Large enough that colours are split across threads (96^2), and laid out in bands (160^2).
  for (const auto& [scene, n] : {std::pair{"hang.json", 96}, std::pair{"drape.json", 96}, std::pair{"hang.json", 160}}) {
    INFO(scene << " at " << n);
    const std::string resolution = "sheet.grid.resolution=[" + std::to_string(n) + "," + std::to_string(n) + "]";
    const std::vector<std::string> big = {n > 100 ? "duration=0.1" : "duration=0.25", resolution};
    const Metrics one = test::runSceneFile(scene, big, 1);
    for (int threads : {2, 3, 8}) {
      const Metrics many = test::runSceneFile(scene, big, threads);
      CHECK(many.threads == threads);
      CHECK(many.stateHash == one.stateHash);
    }
  }
}

TEST_CASE("determinism: ties round a slot's corners give the same bits at 1, 2 and 3 threads", "[determinism]") {
  // A 256^2 sheet with a slot across 80% of it, hung by its top edge: the ways to the pins
  // from below the slot turn at its upper corners (and at particles where lines of sight
  // graze the outline), and more than kParallelThreshold particles are tied to those corners
  // in the first level, so its groups run in parallel.
  SheetDesc desc = test::gridSheet(test::squareGrid(0.5f, 256));
  test::cutSheet(desc, [](float x, float z) { return !(std::abs(x - 0.25f) < 0.2f && std::abs(z - 0.3f) < 0.02f); });
  const std::vector<Vec3>& used = desc.positions;
  std::vector<uint32_t> top;
  for (uint32_t i = 0; i < used.size(); ++i)
    if (used[i].z > 0.5f - 1e-6f) top.push_back(i);
  uint64_t hash1 = 0;
  for (int threads : {1, 2, 3}) {
    World world;
    SheetId id;
    REQUIRE(world.setThreads(threads).ok());
    REQUIRE(world.addSheet(desc, &id).ok());
    REQUIRE(world.pin(id, top).ok());
    for (int k = 0; k < 3; ++k) REQUIRE(world.step(1.0f / 60).ok());
    const TetherStore& ts = stateOf(world).tethers;
    REQUIRE(ts.levelStart.size() >= 2);
    CHECK(ts.levelStart[1] - ts.levelStart[0] >= 2);  // the first level's corners: two or more
    CHECK(ts.groupStart[ts.levelStart[1]] - ts.groupStart[ts.levelStart[0]] >= WorldState::kParallelThreshold);
    if (threads == 1)
      hash1 = world.stateHash();
    else
      CHECK(world.stateHash() == hash1);
  }
}
