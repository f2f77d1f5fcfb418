#pragma once
// The stress suite: scenes where position-based methods are known to fail, the checks every
// run must pass, and a seeded generator of random scenes. Shared by `crease_stress` (which
// writes the README's table) and tests/stress.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/scene.hpp"
#include "tools/scene_runner.hpp"

namespace crease {

// What a run may not exceed. Edge strains are |L'/L - 1|: the largest at the end of the run,
// the largest after any step, and the root mean square at the end (for a compliant sheet,
// whose own weight stretches it).
struct StressLimits {
  double maxEdgeStrain = 0.05;
  double peakEdgeStrain = 1.0;
  double rmsEdgeStrain = INFINITY;
  bool selfIntersections = true;  // with self-collision on, none may intersect
};

// Surviving is less than passing: finite, never inside a box, and no energy gained (strain
// and self-intersections are not judged). Every run must survive.
constexpr StressLimits kSurvivalLimits{
    .maxEdgeStrain = INFINITY, .peakEdgeStrain = INFINITY, .rmsEdgeStrain = INFINITY, .selfIntersections = false};

// A row of tools/scenes/stress/suite.json: a scene file, overrides and its limits.
struct StressRow {
  std::string name;
  std::filesystem::path scene;
  std::vector<std::string> overrides;
  StressLimits limits;
  // Why the default method does not pass this row yet (empty: it passes); such a row must
  // still survive, and the table shows how it fails.
  std::string knownFailure;
};

// Reads the suite; throws SceneError naming the file and the field.
std::vector<StressRow> loadStressSuite(const std::filesystem::path& file);

// Why a run fails the checks (empty: it passed); with kSurvivalLimits, why it did not survive:
// - the state stayed finite;
// - no particle ended a step deeper inside a box than the sheet's thickness;
// - with self-collision on (and limits.selfIntersections), no two triangles ever intersected;
// - energy: kinetic plus gravitational energy never rose above its start by more than 1% of
//   M g L (sheet mass, gravity, rest diagonal) plus what drivers may put in: M (2 v)^2 / 2
//   (v the fastest key of a handle or box: a bounce off it) and M g D (D its farthest offset);
// - the edge strains stayed within the limits.
std::vector<std::string> stressFailures(const Scene& scene, const Metrics& m, const StressLimits& limits);

// The failures as one line, "; " between them.
std::string joinFailures(const std::vector<std::string>& failures);

struct StressOutcome {
  Metrics metrics;
  std::vector<std::string> failures;  // against the row's limits
  std::vector<std::string> survival;  // against kSurvivalLimits
};

// Runs a scene (with `method` as its solver method unless empty; "METHOD+nocap" turns the
// strain cap off, and "METHOD+nochebyshev" Chebyshev acceleration) and checks it.
StressOutcome runStress(const std::filesystem::path& scene, std::vector<std::string> overrides, const std::string& method,
                        const StressLimits& limits, const RunOptions& options);
StressOutcome runStress(const Scene& scene, const StressLimits& limits, const RunOptions& options);

// A random scene (sheet, material, pins, boxes, handles, solver) within the valid ranges,
// the same for the same seed on every machine, as scene JSON; strainCap false turns the strain
// cap off; chebyshev false turns Chebyshev acceleration off.
std::string randomSceneJson(uint64_t seed, bool strainCap = true, bool chebyshev = true);

}  // namespace crease
