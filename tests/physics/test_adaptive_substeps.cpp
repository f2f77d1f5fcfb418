// Adaptive substeps (SolverSettings::maxSubstepFactor): a step that ends strained beyond the
// limit is taken again with twice the substeps, calm steps halve them back, and off is off.
#include <catch2/catch.hpp>

#include <algorithm>
#include <vector>

#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;

namespace {
// The stress suite's swing (a sheet hung by two corners swings into a box) at 1 x 2, without
// the strain cap, which would hold it together on its own (test_strain_cap.cpp).
const std::string kSwing = "stress/swing.json";
const std::string kFixed = R"(solver={"strain_cap": 0})";
const std::string kAdaptive = R"(solver={"max_substep_factor": 16, "strain_cap": 0})";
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
  // The swing's boxes and pins stand still: raised steps that would gain energy are bounded.
  CHECK(adaptive.energyBoundedSteps > 0);
  CHECK(fixed.energyBoundedSteps == 0);
}

namespace {
struct AdaptiveRun {
  std::vector<int> taken;  // substeps each step settled on
  int64_t retries = 0;
};

// Runs the scene to its end and replays every step: restored from a snapshot taken before
// it, a step gives the same bits, count and retries (the count and the hold are state); and a
// step that was retried gives the positions a fresh step at the count it settled on gives (a
// retry starts from exactly the step's start), and its velocities too unless the energy bound
// scaled them.
AdaptiveRun runAndReplay(const Scene& scene) {
  World world, replay, fresh;
  const SheetId sheet = buildWorld(scene, world);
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
      const double kinetic = world.measure(sheet).kineticEnergy, freshKinetic = fresh.measure(sheet).kineticEnergy;
      if (p.energyBounded)
        CHECK(kinetic < freshKinetic);
      else
        CHECK(kinetic == freshKinetic);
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

namespace {
// Random scene 7 of the stress tools: a sheet pinned at three corners sags under `jacobi` at
// 1 x 16 until its strain passes the limit; raising the count then pulls the sag back, and
// before raised steps were bounded that snap gained 4.7e-5 J where the stress suite allows
// 7.1e-6 (1% of M g L). `handles` is the scene's handle list, `height` the sheet's (m).
Scene threeCorners(test::TempDir& dir, const std::string& handles, double height = 0.54542) {
  return loadScene(dir.write("three_corners.json", R"({
    "duration": 0.0583,
    "sheet": { "grid": { "size": [0.14746, 0.054197], "resolution": [14, 21], "origin": [-0.0064094, )" +
                                                          std::to_string(height) + R"(, -0.034385] },
               "material": { "density": 0.057592, "bending_stiffness": 9.0359e-05, "yield_curvature": 68.555,
                             "weakening": 1.7427, "friction": 0.96 },
               "systems": ["stretch", "bend"] },
    "pins": [ { "corner": "top-right" }, { "corner": "bottom-left" }, { "corner": "bottom-right" } ],
    "handles": )" + handles + R"(,
    "solver": { "dt": 0.0041667, "substeps": 1, "iterations": 16, "method": "jacobi", "damping": 0,
                "max_substep_factor": 16 } })"));
}
}  // namespace

TEST_CASE("adaptive substeps: a raised step no driver moves ends with no more energy than it started with",
          "[physics][adaptive]") {
  test::TempDir dir;
  const Scene scene = threeCorners(dir, "[]");
  World world;
  const SheetId sheet = buildWorld(scene, world);
  const auto mechanical = [&] {
    const SheetMeasures m = world.measure(sheet);
    return m.kineticEnergy + m.potentialEnergy;
  };
  const double start = mechanical();
  double highest = start;
  int bounded = 0;
  for (int64_t k = 0; k < scene.steps; ++k) {
    INFO("step " << k);
    const double before = mechanical();
    REQUIRE(world.step(scene.dt).ok());
    const StepProfile& p = world.lastStepProfile();
    const double after = mechanical();
    highest = std::max(highest, after);
    bounded += p.energyBounded;
    if (p.substeps == 1) {
      CHECK_FALSE(p.energyBounded);  // only raised steps are bounded
      continue;
    }
    // A raised step ends with no more energy than it started with, or at rest where its
    // positions alone rose past it.
    CHECK((after <= before + 1e-9 || world.measure(sheet).kineticEnergy == 0));
  }
  CHECK(bounded > 0);
  CHECK(highest - start < 7.1e-6);
}

TEST_CASE("adaptive substeps: a handle moving in a step leaves it unbounded, one letting go at rest is no gain",
          "[physics][adaptive]") {
  test::TempDir dir;
  {
    World world;
    const Scene scene = threeCorners(dir, R"([ { "corner": "top-left", "keys": [ { "t": 0, "offset": [0, 0, 0] },
                                                                      { "t": 0.1, "offset": [0, 0.01, 0] } ] } ])");
    buildWorld(scene, world);
    int raised = 0;
    for (int64_t k = 0; k < scene.steps; ++k) {
      REQUIRE(world.step(scene.dt).ok());
      raised += world.lastStepProfile().substeps > 1;
      CHECK_FALSE(world.lastStepProfile().energyBounded);
    }
    CHECK(raised > 0);
  }
  // A resting handle lets go at 0.03 s, inside a raised step, with the sheet 3 m up: the
  // corner's own energy counts at the step's start as at its end (with the mass it gets
  // back), or its weight times 3 m would read as a gain and stop the sheet dead.
  World world;
  const Scene scene = threeCorners(dir, R"([ { "corner": "top-left", "keys": [ { "t": 0, "offset": [0, 0, 0] } ],
                                                "release": 0.03 } ])", 3.0);
  buildWorld(scene, world);
  bool released = false;
  for (int64_t k = 0; k < scene.steps && !released; ++k) {
    const double t0 = world.time();
    REQUIRE(world.step(scene.dt).ok());
    if (world.time() < 0.03) continue;
    INFO("the step from " << t0 << " s");
    released = true;
    CHECK(world.lastStepProfile().substeps > 1);
    CHECK_FALSE(world.lastStepProfile().energyBounded);
  }
  CHECK(released);
}

TEST_CASE("adaptive substeps: the energy bound keeps a free sheet's momentum and spin unless a box pushed it",
          "[physics][adaptive]") {
  // A free sheet dropped half over a ledge: its overhang swings down and strains the edges at
  // the ledge's rim, and raised steps that would gain energy are bounded. Against the same step
  // at the same count without the bound, a bounded step has the same positions and less
  // kinetic energy. Stopping the deformation's motion keeps the momentum and angular momentum;
  // where that is not enough, the sheet touching the ledge (which can change its momentum) has
  // its rigid motion scaled as a whole, both by one factor, and ends with no more kinetic and
  // potential energy than the step began with.
  test::TempDir dir;
  const Scene scene = loadScene(dir.write("ledge.json", R"({
    "duration": 0.5,
    "sheet": { "grid": { "size": [0.2, 0.2], "resolution": [21, 21], "origin": [0, 0.5, 0] },
               "systems": ["stretch", "bend", "box_collision"] },
    "boxes": [ { "min": [-0.5, -0.1, -0.5], "max": [0.1, 0.4, 0.5], "friction": 0.5 } ],
    "solver": { "substeps": 1, "iterations": 2, "max_substep_factor": 16 } })"));
  World world, fresh;
  const SheetId sheet = buildWorld(scene, world);
  buildWorld(scene, fresh);
  SolverSettings fixed = scene.solver;
  fixed.maxSubstepFactor = 1;
  std::vector<std::byte> before(world.snapshotSize());
  int kept = 0, scaled = 0;
  const auto norm = [](Vec3 a) { return std::sqrt(double(a.x) * a.x + double(a.y) * a.y + double(a.z) * a.z); };
  const auto close = [](Vec3 a, Vec3 b, double s, double tolerance) {
    return std::abs(a.x - s * b.x) <= tolerance && std::abs(a.y - s * b.y) <= tolerance && std::abs(a.z - s * b.z) <= tolerance;
  };
  for (int64_t k = 0; k < scene.steps; ++k) {
    INFO("step " << k);
    const SheetMeasures start = world.measure(sheet);
    REQUIRE(world.snapshot(before).ok());
    REQUIRE(world.step(scene.dt).ok());
    const StepProfile p = world.lastStepProfile();
    if (!p.energyBounded) continue;
    fixed.substeps = p.substeps;
    REQUIRE(fresh.setSolver(fixed).ok());
    REQUIRE(fresh.restore(before).ok());
    REQUIRE(fresh.step(scene.dt).ok());
    const SheetMeasures a = world.measure(sheet), b = fresh.measure(sheet);
    CHECK(world.stateHash() == fresh.stateHash());
    CHECK(a.kineticEnergy < b.kineticEnergy);
    const double p0 = norm(b.momentum), l0 = norm(b.angularMomentum);
    const double factor = norm(a.momentum) / p0;
    CHECK(factor <= 1 + 1e-5);
    CHECK(close(a.momentum, b.momentum, factor, 1e-5 * p0 + 1e-12));
    CHECK(close(a.angularMomentum, b.angularMomentum, factor, 1e-4 * l0 + 1e-14));
    if (factor > 1 - 1e-5) {
      ++kept;
    } else {
      ++scaled;
      // At the start's energy, or at rest where the positions alone rose past it.
      const double e0 = start.kineticEnergy + start.potentialEnergy, e1 = a.kineticEnergy + a.potentialEnergy;
      INFO("factor " << factor << ", energy " << e1 << " J against " << e0 << " at the start");
      CHECK((e1 <= e0 + 1e-6 * std::abs(e0) || a.kineticEnergy == 0));
    }
  }
  CHECK(kept > 0);
  CHECK(scaled > 0);
}

TEST_CASE("adaptive substeps: a sheet dropped on a post tries the most before it gives up", "[physics][adaptive]") {
  // The sheet lands on a 4 cm post at 3 m/s. From the impact step's start, 2 substeps cut the
  // strain 2% below 1 substep's, 16 cut it 70%: one doubling judges too soon.
  test::TempDir dir;
  const auto file = dir.write("post.json", R"({
    "duration": 1.0,
    "sheet": { "grid": { "size": [0.2, 0.2], "resolution": [21, 21], "origin": [0, 1.0, 0] },
               "systems": ["stretch", "bend", "box_collision"] },
    "boxes": [ { "min": [0.08, 0.0, 0.08], "max": [0.12, 0.5, 0.12] } ],
    "solver": { "substeps": 1, "iterations": 2, "max_substep_factor": 16, "strain_cap": 0 } })");
  RunOptions options;
  const Metrics adaptive = runScene(loadScene(file), options);
  const Metrics fixed = runScene(loadScene(file, {"solver.max_substep_factor=1"}), options);
  REQUIRE(adaptive.finite);
  CHECK(fixed.peakEdgeStrain > 10);  // torn: the sheet slides off the post in strips (22 measured)
  CHECK(adaptive.peakEdgeStrain < 1);
  CHECK(adaptive.maxSubsteps == 16);
}

TEST_CASE("adaptive substeps: a sheet the solve drags into a box has touched it", "[physics][adaptive]") {
  // The energy bound may scale a sheet's rigid motion only where it touched a box in the step
  // (boundRaisedStepEnergy). A handle jumps 10 cm in one step, and the stretch solve drags the
  // column behind it into a thin box that no predicted position comes near: only the last
  // box pass finds it there. A substep factor of 2 takes the adaptive path, which keeps the
  // flag; the strain limit is set so high that no retry is taken (a retry at 2 substeps would
  // start its second with the dragged column moving, and predict it into the box).
  test::TempDir dir;
  const Scene scene = loadScene(dir.write("drag.json", R"({
    "duration": 0.0166667, "gravity": [0, 0, 0],
    "sheet": { "grid": { "size": [0.04, 0.04], "resolution": [4, 4], "origin": [0, 0.5, 0] },
               "systems": ["stretch", "box_collision"] },
    "handles": [ { "region": { "min": [0.035, 0, -1], "max": [1, 1, 1] },
                   "keys": [ { "t": 0, "offset": [0, 0, 0] }, { "t": 0.0166667, "offset": [0.1, 0, 0] } ] } ],
    "boxes": [ { "min": [0.125, 0.45, -0.1], "max": [0.135, 0.55, 0.1] } ],
    "solver": { "substeps": 1, "iterations": 50, "max_substep_factor": 2, "strain_limit": 10,
                "strain_cap": 0 } })"));
  World world;
  const SheetId sheet = buildWorld(scene, world);
  REQUIRE(world.step(scene.dt).ok());
  const StepProfile p = world.lastStepProfile();
  INFO(p.substeps << " substeps, " << p.boxContacts << " contacts found before the solve");
  CHECK(p.boxContacts == 0);
  std::vector<Vec3> x(world.particleCount(sheet));
  REQUIRE(world.copyPositions(sheet, x).ok());
  // The dragged column was pushed out to a face of the box (0.125 to 0.135 m): none is left inside.
  CHECK(std::none_of(x.begin(), x.end(), [](Vec3 q) { return q.x > 0.1251f && q.x < 0.1349f; }));
  CHECK(std::any_of(x.begin(), x.end(), [](Vec3 q) { return q.x > 0.12f && q.x < 0.1375f; }));
  REQUIRE(world.state().touchedBox.size() == 1);
  CHECK(world.state().touchedBox[0] == 1);
}
