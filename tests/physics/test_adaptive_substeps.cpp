// Adaptive substeps (SolverSettings::maxSubstepFactor): a step that ends strained beyond the
// limit is taken again with twice the substeps, calm steps halve them back, and off is off.
#include <catch2/catch.hpp>

#include <vector>

#include "test_support.hpp"

using namespace crease;

namespace {
// The stress suite's swing (a sheet hung by two corners swings into a box) at 1 x 2.
const std::string kSwing = "stress/swing.json";
const std::string kFixed = "solver={}";
const std::string kAdaptive = R"(solver={"max_substep_factor": 16})";
}  // namespace

TEST_CASE("adaptive substeps: the swing at 1 x 2 holds together with them and tears without", "[physics][adaptive]") {
  const Metrics fixed = test::runSceneFile(kSwing, {kFixed});
  const Metrics adaptive = test::runSceneFile(kSwing, {kAdaptive});
  REQUIRE(fixed.finite);
  REQUIRE(adaptive.finite);
  // Fixed: edges beside the box reach 7x their length (6.47 measured); adaptive: 0.46.
  CHECK(fixed.peakEdgeStrain > 3);
  CHECK(adaptive.peakEdgeStrain < 1);
  // Off means off: every fixed step takes the setting.
  CHECK(fixed.maxSubsteps == 1);
  CHECK(fixed.meanSubsteps == 1);
  CHECK(adaptive.maxSubsteps == 16);
}

TEST_CASE("adaptive substeps: a strained step is taken again with more, calm halves them, a snapshot carries them",
          "[physics][adaptive]") {
  const Scene scene = loadScene(test::scenePath(kSwing), {kAdaptive});
  World world;
  buildWorld(scene, world);
  std::vector<int> taken;
  std::vector<std::byte> saved;
  int64_t savedAt = -1;
  bool retried = false;
  for (int64_t k = 0; k < scene.steps; ++k) {
    REQUIRE(world.step(scene.dt).ok());
    const StepProfile p = world.lastStepProfile();
    taken.push_back(p.substeps);
    retried = retried || p.retries > 0;
    if (savedAt < 0 && taken.back() >= 8) {  // mid-swing: the next step's count is state
      saved.resize(world.snapshotSize());
      REQUIRE(world.snapshot(saved).ok());
      savedAt = k;
    }
  }
  REQUIRE(savedAt >= 0);
  CHECK(retried);
  bool fell = false;
  for (size_t k = 1; k < taken.size(); ++k) {
    INFO("step " << k << ": " << taken[k - 1] << " -> " << taken[k]);
    const int n = taken[k];
    CHECK((n == 1 || n == 2 || n == 4 || n == 8 || n == 16));  // doublings of the setting, up to 16x
    CHECK(2 * n >= taken[k - 1]);                               // a step falls by half at most
    fell = fell || 2 * n == taken[k - 1];
  }
  CHECK(fell);
  CHECK(taken.back() < 16);  // the swing has calmed by its end

  World replay;
  buildWorld(scene, replay);
  REQUIRE(replay.restore(saved).ok());
  for (int64_t k = savedAt + 1; k < scene.steps; ++k) {
    REQUIRE(replay.step(scene.dt).ok());
    CHECK(replay.lastStepProfile().substeps == taken[size_t(k)]);
  }
  CHECK(replay.stateHash() == world.stateHash());
}
