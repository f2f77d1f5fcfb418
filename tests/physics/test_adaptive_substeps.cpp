// Adaptive substeps (SolverSettings::maxSubstepFactor): a step that ends strained beyond the
// limit is taken again with twice the substeps, calm steps halve them back, and off is off.
#include <catch2/catch.hpp>

#include <algorithm>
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

namespace {
struct AdaptiveRun {
  std::vector<int> taken;  // substeps each step settled on
  int64_t retries = 0;
};

// Runs the scene to its end and replays every step: restored from a snapshot taken before
// it, a step gives the same bits, count and retries (the count and the hold are state); and a
// step that was retried gives the bits a fresh step at the count it settled on gives (a
// retry starts from exactly the step's start).
AdaptiveRun runAndReplay(const Scene& scene) {
  World world, replay, fresh;
  buildWorld(scene, world);
  buildWorld(scene, replay);
  buildWorld(scene, fresh);
  SolverSettings fixed = scene.solver;
  fixed.maxSubstepFactor = 1;
  std::vector<std::byte> before(world.snapshotSize());
  AdaptiveRun run;
  for (int64_t k = 0; k < scene.steps; ++k) {
    INFO("step " << k);
    REQUIRE(world.snapshot(before).ok());
    REQUIRE(world.step(scene.dt).ok());
    const StepProfile p = world.lastStepProfile();
    run.taken.push_back(p.substeps);
    run.retries += p.retries;
    REQUIRE(replay.restore(before).ok());
    REQUIRE(replay.step(scene.dt).ok());
    CHECK(replay.lastStepProfile().substeps == p.substeps);
    CHECK(replay.lastStepProfile().retries == p.retries);
    CHECK(replay.stateHash() == world.stateHash());
    if (p.retries > 0) {
      fixed.substeps = p.substeps;
      REQUIRE(fresh.setSolver(fixed).ok());
      REQUIRE(fresh.restore(before).ok());
      REQUIRE(fresh.step(scene.dt).ok());
      CHECK(fresh.stateHash() == world.stateHash());
      CHECK(fresh.time() == world.time());
    }
  }
  return run;
}
}  // namespace

TEST_CASE("adaptive substeps: a strained step is taken again with more, calm halves them, every step replays",
          "[physics][adaptive]") {
  const AdaptiveRun run = runAndReplay(loadScene(test::scenePath(kSwing), {kAdaptive}));
  CHECK(run.retries > 0);
  const std::vector<int>& taken = run.taken;
  bool fell = false;
  for (size_t k = 1; k < taken.size(); ++k) {
    INFO("step " << k << ": " << taken[k - 1] << " -> " << taken[k]);
    const int n = taken[k];
    CHECK((n == 1 || n == 2 || n == 4 || n == 8 || n == 16));  // doublings of the setting, up to 16x
    CHECK(2 * n >= taken[k - 1]);                               // a step falls by half at most
    fell = fell || 2 * n == taken[k - 1];
  }
  CHECK(fell);
  CHECK(*std::max_element(taken.begin(), taken.end()) == 16);
  CHECK(taken.back() < 16);  // the swing has calmed by its end
}

TEST_CASE("adaptive substeps: a strain that more substeps do not cut holds the count", "[physics][adaptive]") {
  // A handle drags one corner of a sheet pinned at the opposite one out to twice their distance:
  // no number of substeps satisfies it, and more only shake it harder.
  test::TempDir dir;
  const auto file = dir.write("overreach.json", R"({
    "duration": 1.0,
    "sheet": { "grid": { "size": [0.1, 0.1], "resolution": [11, 11] } },
    "pins": [ { "corner": "top-left" } ],
    "handles": [ { "corner": "bottom-right",
                   "keys": [ { "t": 0, "offset": [0, 0, 0] }, { "t": 0.5, "offset": [0.1, 0, -0.1] } ] } ],
    "solver": { "substeps": 2, "iterations": 10, "max_substep_factor": 16 } })");
  const Scene scene = loadScene(file);
  const AdaptiveRun run = runAndReplay(scene);
  // The first step tries 4, which cuts the strain by under a tenth, and is taken at 2 again;
  // every later step holds 2 without trying.
  CHECK(run.retries == 2);
  CHECK(std::all_of(run.taken.begin(), run.taken.end(), [](int n) { return n == 2; }));
  World world;
  const SheetId sheet = test::runToEnd(scene, world);
  CHECK(world.measure(sheet).maxEdgeStrain > 1);  // still beyond the limit: held, not calm
}
