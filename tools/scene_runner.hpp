#pragma once
// Runs a scene step by step and gathers the metrics of DESIGN 3.2. Shared by the
// command line, the tests and the benchmarks.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tools/scene.hpp"

namespace crease {

struct RunOptions {
  int threads = 1;                       // 0 = every hardware thread
  std::optional<std::filesystem::path> out;  // where metrics.json (and frames, picture) go
  bool writeObj = false;                 // a frame per step under out/frames
  bool writeTrace = false;               // out/trace.csv: a row per finite step (kTraceColumns)
  bool writePng = false;                 // out/final.png
  int64_t pngEvery = 0;                  // also out/frames/frame_NNNNN.png every this many steps (0: none)
  std::vector<double> pngAt;             // times (s) pictured side by side in out/strip.png
  std::function<void(int64_t step, int64_t steps)> progress;
};

struct Metrics {
  std::string scene, method;
  size_t particles = 0, edges = 0, stencils = 0;
  int stretchColours = 0, bendColours = 0, threads = 1, substeps = 1, iterations = 1;
  int64_t steps = 0;         // steps taken
  double msPerStep = 0;      // median over steps of World::step alone
  double meanMsPerStep = 0;  // the mean beside the median: a few costly steps hide in a median
  int64_t strainCapPasses = 0;     // StepProfile::strainCapPasses summed over the run
  double selfCollisionMsPerStep = 0;  // median over steps of its self-collision broad and narrow phase
  bool finite = true;
  Vec3 angularMomentum;
  double maxEdgeStrain = 0, rmsEdgeStrain = 0, bendingEnergy = 0, kineticEnergy = 0, maxSpeed = 0, maxDrop = 0;
  std::optional<double> foldAngleDeg, maxFoldAngleDeg;
  std::optional<double> creaseOffset;  // m (World::creaseOffset), with a probe and a yielded hinge
  int64_t selfIntersections = 0, maxSelfIntersections = 0;
  int64_t sleepingSheets = 0;  // at the end (SheetDesc::sleep)
  int64_t asleepSteps = 0;     // steps after which the sheet slept
  // Over the run (measured after every step, outside the timed region): the stress suite's
  // checks. The gain is of kinetic plus gravitational energy over its value before the first
  // step: elastic energy is left out, because an unconverged solve leaves stiff hinges bent
  // more than their true stiffness allows, and their measured energy is not what it stored.
  double totalEnergy = 0, initialTotalEnergy = 0, maxMechanicalEnergyGain = 0, maxKineticEnergy = 0;
  double peakEdgeStrain = 0, maxPenetration = 0;
  double maxPlasticCurvature = 0, maxDamage = 0;
  int64_t plasticStencils = 0;
  int64_t refinements = 0;   // edges split in the run (sheet.refine)
  int64_t particlesEnd = 0;  // the sheet's particles at the end
  uint64_t stateHash = 0;
  std::string globalSolve = "off";  // what ran (WorldInfo::globalSolve)
  int64_t globalFactorizations = 0;
  std::string error;  // why the run stopped early (non-finite state), empty otherwise
};

// One step's figures, as MetricsRecorder::record measured them (measures and the counts are
// left zero after a step that failed).
struct StepRecord {
  StepProfile profile;
  SheetMeasures measures;
  double mechanicalEnergyGain = 0;  // kinetic + gravitational over the run's start, J
  int64_t selfIntersections = 0;
};

// Gathers a run's metrics step by step (runScene's, and the viewer's): built once the world
// holds the scene, told of every step, and asked for the metrics at the end.
class MetricsRecorder {
 public:
  MetricsRecorder(const Scene& scene, const World& world, SheetId sheet);
  StepRecord record(const World& world, double stepMs, const Status& status);
  Metrics finish(const World& world) const;

 private:
  const Scene& scene_;
  SheetId sheet_;
  SheetMeasures start_;
  Metrics m_;
  std::vector<double> stepMs_, selfMs_;
  double maxFold_ = -1;
};

// Throws SceneError if the scene cannot be built. A run that becomes non-finite returns
// metrics with finite = false and the error set.
Metrics runScene(const Scene& scene, const RunOptions& options);

std::string metricsToJson(const Metrics& m);

// trace.csv's header: per step, its time and cost, the energies, the most strained edge (its
// particles in the mesh's order, its signed strain and its rest midpoint), self-intersecting
// triangle pairs, the deepest box or collider penetration and the strain cap's passes.
inline constexpr const char* kTraceColumns =
    "step,time_s,ms,substeps,kinetic_energy_j,mechanical_energy_gain_j,max_edge_strain,edge_a,edge_b,edge_strain,"
    "edge_rest_x,edge_rest_y,edge_rest_z,self_intersections,penetration_m,strain_cap_passes";
std::string hashToHex(uint64_t h);
// Writes text to file through a temporary, so a reader never sees half of it; throws SceneError.
void writeFileAtomically(const std::filesystem::path& file, const std::string& text);
// An OBJ of the positions and triangles (indices from 0); throws SceneError.
void writeObj(const std::filesystem::path& file, const std::vector<Vec3>& x, const std::vector<std::array<uint32_t, 3>>& tris);

}  // namespace crease
