// Determinism (DESIGN 2): the same scene gives bit-identical results on every run and
// at any thread count.
#include <catch2/catch.hpp>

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

TEST_CASE("determinism: adaptive substeps rise the same way at 1, 2 and 3 threads", "[determinism]") {
  // A 96^2 drape at 10 steps a second strains beyond the limit: the substeps rise.
  const std::vector<std::string> strained = {"duration=0.5", "sheet.grid.resolution=[96,96]", "solver.dt=0.1",
                                             "solver.max_substep_factor=16"};
  const Metrics one = test::runSceneFile("drape.json", strained, 1);
  CHECK(one.maxSubsteps > one.substeps);
  for (int threads : {2, 3}) {
    const Metrics many = test::runSceneFile("drape.json", strained, threads);
    CHECK(many.stateHash == one.stateHash);
    CHECK(many.meanSubsteps == one.meanSubsteps);
  }
}
