#pragma once
// The stress suite: scenes where position-based methods are known to fail, the checks every
// run must pass, and a seeded generator of random scenes. Shared by `crease_stress` (which
// writes the README's table) and tests/stress.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/scene.hpp"
#include "tools/scene_runner.hpp"

namespace crease {

// What a run may not exceed. Edge strains are |L'/L - 1|: at the end of the run, and the
// largest after any step.
struct StressLimits {
  double maxEdgeStrain = 0.05;
  double peakEdgeStrain = 1.0;
};

// A row of tools/scenes/stress/suite.json: a scene file, overrides and its limits.
struct StressRow {
  std::string name;
  std::filesystem::path scene;
  std::vector<std::string> overrides;
  StressLimits limits;
};

// Reads the suite; throws SceneError naming the file and the field.
std::vector<StressRow> loadStressSuite(const std::filesystem::path& file);

// Why a run fails the checks (empty: it passed):
// - the state stayed finite;
// - no particle ended a step deeper inside a box than the sheet's thickness;
// - with self-collision on, no two triangles ever intersected;
// - energy: a scene without handles or moving boxes never gained kinetic plus gravitational
//   energy beyond 1% of M g L (sheet mass, gravity, rest diagonal); a driven scene's kinetic energy
//   stayed under M (2 v + sqrt(2 g L))^2 / 2, v the fastest key of any handle or box;
// - the edge strains stayed within the limits.
std::vector<std::string> stressFailures(const Scene& scene, const Metrics& m, const StressLimits& limits);

// A random scene (sheet, material, pins, boxes, handles, solver) within the valid ranges,
// the same for the same seed on every machine, as scene JSON.
std::string randomSceneJson(uint64_t seed);

}  // namespace crease
