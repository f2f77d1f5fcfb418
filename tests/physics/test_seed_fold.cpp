// The seed experiment (Miyaguchi, Atsuta, Mukai 2019): two opposite corners brought
// together over the sheet, a box presses the loop flat and lifts, the handles let go.
// Plasticity keeps the fold; an elastic sheet springs back.
#include <catch2/catch.hpp>

#include "test_support.hpp"

using namespace crease;

TEST_CASE("seed: the pressed fold reaches 150 degrees and plasticity keeps at least 60 after unloading",
          "[physics][plasticity][seed]") {
  const Metrics m = test::runSceneFile("seed_fold.json");
  REQUIRE(m.finite);
  CHECK(m.particles == 121);
  CHECK(m.iterations == 5);
  REQUIRE(m.maxFoldAngleDeg);
  CHECK(*m.maxFoldAngleDeg >= 150.0);
  CHECK(*m.foldAngleDeg >= 60.0);
  CHECK(m.plasticStencils > 0);
  CHECK(m.maxDamage > 0);
}

TEST_CASE("seed: without plasticity and damage the sheet springs back to within 15 degrees of flat",
          "[physics][plasticity][seed]") {
  const Metrics m =
      test::runSceneFile("seed_fold.json", {R"(sheet.systems=["stretch","bend","box_collision","self_collision"])"});
  REQUIRE(m.finite);
  CHECK(*m.maxFoldAngleDeg >= 150.0);  // it was pressed just the same
  CHECK(*m.foldAngleDeg <= 15.0);
  CHECK(m.plasticStencils == 0);
}

TEST_CASE("seed: plasticity gives the same bits at 1 and 2 threads", "[determinism][plasticity][seed]") {
  CHECK(test::runSceneFile("seed_fold.json", {}, 1).stateHash == test::runSceneFile("seed_fold.json", {}, 2).stateHash);
  // Large enough that the plastic and damage passes and the sweeps split across threads.
  const std::vector<std::string> big = {"duration=1.2", "sheet.grid.resolution=[64,64]"};
  CHECK(test::runSceneFile("seed_fold.json", big, 1).stateHash == test::runSceneFile("seed_fold.json", big, 2).stateHash);
}
