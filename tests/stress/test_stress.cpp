// The stress suite (tools/scenes/stress/suite.json) with the default method, seeded random
// scenes, and the checks themselves.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdlib>

#include "test_support.hpp"
#include "tools/stress.hpp"

using namespace crease;

// Runs rows [first, last) of the suite (0-based; the test names count from 1) with the default
// method. The suite is split in two test cases so that ctest runs them side by side: under ASan
// the whole suite took 452 s, the critical path of .ci/run's sanitized pass (761 s on 2 cores).
static void checkSuiteRows(size_t first, size_t last) {
  const auto rows = loadStressSuite(test::scenePath("stress/suite.json"));
  REQUIRE(rows.size() >= 19);
  RunOptions options;
  for (size_t k = first; k < std::min(last, rows.size()); ++k) {
    const StressRow& row = rows[k];
    const StressOutcome outcome = runStress(row.scene, row.overrides, "colored-gs", row.limits, options);
    INFO(row.name << ": " << (outcome.failures.empty() ? "passes" : joinFailures(outcome.failures)));
    CHECK(outcome.survival.empty());
    if (row.knownFailure.empty())
      CHECK(outcome.failures.empty());
    else
      CHECK_FALSE(outcome.failures.empty());  // a known failure that passes now: remove its note
  }
}

// Bad input exits 2 with a message, as `crease` does (CLI11's own codes before), and an
// unwritable table fails before the rows run, not minutes later.
TEST_CASE("stress: crease_stress exits 2 on a bad flag or value and on a table it cannot write", "[stress]") {
  std::string err;
  CHECK(test::runCli("--bogus", &err, CREASE_STRESS_BIN) == 2);
  CHECK_THAT(err, Catch::Contains("--bogus"));
  CHECK(test::runCli("--threads -1", &err, CREASE_STRESS_BIN) == 2);
  CHECK_THAT(err, Catch::Contains("--threads"));
  CHECK(test::runCli("--table /nonexistent/table.md", &err, CREASE_STRESS_BIN) == 2);
  CHECK_THAT(err, Catch::Contains("/nonexistent/table.md"));
  CHECK(test::runCli("--methods nosuch", &err, CREASE_STRESS_BIN) == 2);
  CHECK_THAT(err, Catch::Contains("nosuch"));
}

// The 10th row (the 256 x 256 hang) takes over half of the suite's time and the 15th (the
// crumple) a quarter: each half has one of them.
TEST_CASE("stress: rows 1 to 12 of the suite: the default method passes each and survives any known failure",
          "[stress]") {
  checkSuiteRows(0, 12);
}

TEST_CASE("stress: rows 13 to the last of the suite: the default method passes each and survives any known failure",
          "[stress]") {
  checkSuiteRows(12, SIZE_MAX);
}

TEST_CASE("stress: 200 seeded random scenes survive, and without the strain cap too (a failure names its seed)",
          "[stress][random]") {
  RunOptions options;
  // .ci/run's ASan + UBSan pass runs the first CREASE_RANDOM_SCENES of them: the plain build ran
  // all 200 just before (60 s), and 200 took 430 s under ASan.
  const char* count = std::getenv("CREASE_RANDOM_SCENES");
  const uint64_t seeds = count ? std::strtoull(count, nullptr, 10) : 200;
  REQUIRE(seeds >= 1);
  REQUIRE(seeds <= 200);
  for (const bool cap : {true, false})
    for (uint64_t seed = 1; seed <= seeds; ++seed) {
      const std::string text = randomSceneJson(seed, cap);
      const StressOutcome outcome =
          runStress(parseScene(text, "random_" + std::to_string(seed) + ".json"), kSurvivalLimits, options);
      INFO("seed " << seed << " (replay: crease_stress --random 1 --seed " << seed
                   << (cap ? "" : " --nocap") << "): "
                   << joinFailures(outcome.survival) << "\n" << text);
      CHECK(outcome.survival.empty());
    }
  const std::string plain = randomSceneJson(7), uncapped = randomSceneJson(7, false);
  CHECK(plain.find("strain_cap") == std::string::npos);  // the default
  CHECK(uncapped.find("\"strain_cap\": 0") != std::string::npos);
  CHECK(randomSceneJson(7) == randomSceneJson(7));
  CHECK(randomSceneJson(7) != randomSceneJson(8));
}

TEST_CASE("stress: the checks name what went wrong", "[stress]") {
  const Scene scene = loadScene(test::scenePath("stress/swing.json"));
  Metrics good;
  good.maxEdgeStrain = 0.01;
  good.peakEdgeStrain = 0.2;
  CHECK(stressFailures(scene, good, {}).empty());
  const auto failing = [&](auto change) {
    Metrics m = good;
    change(m);
    return joinFailures(stressFailures(scene, m, {}));
  };
  using Catch::Matchers::Contains;
  CHECK_THAT(failing([](Metrics& m) { m.finite = false, m.error = "step 3: particle 7"; }), Contains("non-finite") && Contains("particle 7"));
  CHECK_THAT(failing([](Metrics& m) { m.maxPenetration = 2e-4; }), Contains("inside a box or collider by 0.2 mm"));
  CHECK(failing([](Metrics& m) { m.maxPenetration = 0.9e-4; }).empty());  // within the paper's thickness
  CHECK_THAT(failing([](Metrics& m) { m.maxSelfIntersections = 3; }), Contains("3 intersecting"));
  CHECK_THAT(failing([](Metrics& m) { m.maxEdgeStrain = 0.06; }), Contains("end strain 0.06"));
  CHECK_THAT(failing([](Metrics& m) { m.peakEdgeStrain = 1.5; }), Contains("peak strain 1.5"));
  // RMS strain is judged only where a row sets a limit (the rubbery sheet).
  Metrics stretched = good;
  stretched.rmsEdgeStrain = 0.3;
  CHECK(stressFailures(scene, stretched, {}).empty());
  StressLimits rms;
  rms.rmsEdgeStrain = 0.23;
  CHECK_THAT(joinFailures(stressFailures(scene, stretched, rms)), Contains("RMS strain 0.3 (> 0.23)"));
  // Swing: a 0.2 m paper square (3.2 g) under 9.81 m/s^2, diagonal 0.283 m: 1% is 8.9e-5 J.
  CHECK(failing([](Metrics& m) { m.maxMechanicalEnergyGain = 8e-5; }).empty());
  CHECK_THAT(failing([](Metrics& m) { m.maxMechanicalEnergyGain = 1e-4; }), Contains("energy +"));
  // Survival ignores strain and crossings, never energy, boxes or finiteness.
  Metrics strained = good;
  strained.maxEdgeStrain = strained.peakEdgeStrain = strained.rmsEdgeStrain = 50;
  strained.maxSelfIntersections = 10;
  CHECK(stressFailures(scene, strained, kSurvivalLimits).empty());
  strained.maxMechanicalEnergyGain = 1.0;
  CHECK_FALSE(stressFailures(scene, strained, kSurvivalLimits).empty());
}

TEST_CASE("stress: a malformed suite names the row and the field", "[stress][input]") {
  test::TempDir dir;
  const auto errorOf = [&](const std::string& text) -> std::string {
    try {
      loadStressSuite(dir.write("suite.json", text));
    } catch (const SceneError& e) {
      return e.what();
    }
    return "";
  };
  using Catch::Matchers::Contains;
  CHECK_THAT(errorOf("{"), Contains("suite.json") && Contains("malformed JSON"));
  CHECK_THAT(errorOf(R"({"rows": [{"name": "a"}]})"), Contains("rows[0]") && Contains("scene"));
  CHECK_THAT(errorOf(R"({"rows": [{"name": "a", "scene": "s.json", "colour": 1}]})"), Contains("rows[0]: colour"));
  CHECK_THAT(errorOf(R"({"rows": [{"name": "a", "scene": "s.json", "max_edge_strain": -1}]})"),
             Contains("rows[0]: max_edge_strain"));
  CHECK_THAT(errorOf(R"({"rows": [{"name": "a", "scene": "s.json", "rms_edge_strain": "high"}]})"),
             Contains("rows[0]: rms_edge_strain"));
  CHECK_THAT(errorOf(R"({"rows": [{"name": "a", "scene": "s.json", "known_failure": ""}]})"), Contains("known_failure"));
  CHECK(errorOf(R"({"rows": [{"name": "a", "scene": "s.json", "set": ["solver.iterations=3"]}]})").empty());
}
