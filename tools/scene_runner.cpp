#include "tools/scene_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "tools/render.hpp"

namespace crease {
namespace fs = std::filesystem;

void writeFileAtomically(const fs::path& file, const std::string& text) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) throw SceneError(file.string() + ": cannot write");
  }
  fs::rename(tmp, file);
}

void writeObj(const fs::path& file, const std::vector<Vec3>& x, const std::vector<std::array<uint32_t, 3>>& tris) {
  std::ostringstream s;
  s.precision(9);
  for (const Vec3& p : x) s << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
  for (const auto& t : tris) s << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  writeFileAtomically(file, s.str());
}

namespace {

// The boxes where their keyframes put them at time t (for pictures).
std::vector<RenderBox> boxesAt(const Scene& scene, double t) {
  std::vector<RenderBox> boxes;
  for (const BoxDesc& b : scene.boxes) {
    Vec3 o{};
    const auto& keys = b.keys;
    if (!keys.empty()) {
      size_t k = 0;
      while (k + 1 < keys.size() && keys[k + 1].time <= t) ++k;
      o = keys[k].offset;
      if (k + 1 < keys.size() && t > keys[k].time) {
        const float u = float((t - keys[k].time) / (keys[k + 1].time - keys[k].time));
        o = {o.x + u * (keys[k + 1].offset.x - o.x), o.y + u * (keys[k + 1].offset.y - o.y),
             o.z + u * (keys[k + 1].offset.z - o.z)};
      }
    }
    boxes.push_back({{b.min.x + o.x, b.min.y + o.y, b.min.z + o.z}, {b.max.x + o.x, b.max.y + o.y, b.max.z + o.z}});
  }
  return boxes;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

std::string hashToHex(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

MetricsRecorder::MetricsRecorder(const Scene& scene, const World& world, SheetId sheet)
    : scene_(scene), sheet_(sheet), start_(world.measure(sheet)) {
  const WorldInfo info = world.info();
  m_.scene = scene.name;
  m_.method = methodName(scene.solver.method);
  m_.particles = info.particles;
  m_.edges = info.edges;
  m_.stencils = info.stencils;
  m_.threads = info.threads;
  m_.substeps = scene.solver.substeps;
  m_.iterations = scene.solver.iterations;
  m_.initialTotalEnergy = start_.totalEnergy;
  stepMs_.reserve(size_t(std::max<int64_t>(0, scene.steps)));
}

StepRecord MetricsRecorder::record(const World& world, double ms, const Status& status) {
  stepMs_.push_back(ms);
  const StepProfile profile = world.lastStepProfile();
  selfMs_.push_back(profile.selfCollisionMs);
  m_.strainCapPasses += profile.strainCapPasses;
  ++m_.steps;
  StepRecord r;
  r.profile = profile;
  if (!status.ok()) {
    m_.finite = false;
    m_.error = "step " + std::to_string(m_.steps) + ": " + status.message;
    return r;
  }
  // Diagnostics that feed the metrics only: outside the timed region.
  if (scene_.foldLine) maxFold_ = std::max(maxFold_, world.foldAngleDeg(sheet_, *scene_.foldLine));
  r.selfIntersections = world.selfIntersections(sheet_);
  m_.maxSelfIntersections = std::max(m_.maxSelfIntersections, r.selfIntersections);
  r.measures = world.measure(sheet_);
  const SheetMeasures& now = r.measures;
  r.mechanicalEnergyGain = now.kineticEnergy + now.potentialEnergy - start_.kineticEnergy - start_.potentialEnergy;
  m_.maxMechanicalEnergyGain = std::max(m_.maxMechanicalEnergyGain, r.mechanicalEnergyGain);
  m_.maxKineticEnergy = std::max(m_.maxKineticEnergy, now.kineticEnergy);
  m_.peakEdgeStrain = std::max(m_.peakEdgeStrain, now.maxEdgeStrain);
  m_.maxPenetration = std::max(m_.maxPenetration, now.penetration);
  m_.asleepSteps += now.asleep;
  return r;
}

Metrics MetricsRecorder::finish(const World& world) const {
  Metrics m = m_;
  m.msPerStep = median(stepMs_);
  m.meanMsPerStep = std::accumulate(stepMs_.begin(), stepMs_.end(), 0.0) / double(std::max<size_t>(1, stepMs_.size()));
  m.selfCollisionMsPerStep = median(selfMs_);
  const SheetMeasures end = world.measure(sheet_);
  m.finite = m.finite && end.finite;
  m.sleepingSheets = end.asleep;
  m.maxEdgeStrain = end.maxEdgeStrain;
  m.angularMomentum = end.angularMomentum;
  m.rmsEdgeStrain = end.rmsEdgeStrain;
  m.bendingEnergy = end.bendingEnergy;
  m.kineticEnergy = end.kineticEnergy;
  m.totalEnergy = end.totalEnergy;
  m.maxSpeed = end.maxSpeed;
  m.maxDrop = std::max(0.0, end.maxDrop);
  m.maxPlasticCurvature = end.maxPlasticCurvature;
  m.maxDamage = end.maxDamage;
  m.plasticStencils = end.plasticStencils;
  m.refinements = end.refinements;
  m.particlesEnd = int64_t(world.particleCount(sheet_));
  if (scene_.foldLine && m.finite) {
    m.foldAngleDeg = world.foldAngleDeg(sheet_, *scene_.foldLine);
    m.maxFoldAngleDeg = maxFold_;
    if (const double offset = world.creaseOffset(sheet_, *scene_.foldLine); !std::isnan(offset)) m.creaseOffset = offset;
  }
  m.selfIntersections = m.finite ? world.selfIntersections(sheet_) : 0;
  m.stateHash = world.stateHash();
  const WorldInfo endInfo = world.info();
  m.stretchColours = endInfo.stretchColours;
  m.bendColours = endInfo.bendColours;
  m.globalSolve = globalSolveName(endInfo.globalSolve);
  m.globalFactorizations = endInfo.globalFactorizations;
  return m;
}

Metrics runScene(const Scene& scene, const RunOptions& options) {
  World world;
  if (Status s = world.setThreads(options.threads); !s.ok()) throw SceneError("--threads: " + s.message);
  const SheetId sheet = buildWorld(scene, world);
  const auto must = [&](const Status& s) {  // calls on the scene's own sheet
    if (!s.ok()) throw SceneError(scene.file.string() + ": " + s.message);
  };
  must(world.bake());  // set-up is not a step
  MetricsRecorder recorder(scene, world, sheet);

  std::vector<Vec3> positions(world.particleCount(sheet));
  std::vector<std::array<uint32_t, 3>> triangles(world.triangleCount(sheet));
  must(world.copyTriangles(sheet, triangles));
  if (options.out) {
    fs::create_directories(*options.out);
    if (options.writeObj || options.pngEvery > 0) fs::create_directories(*options.out / "frames");
  }

  std::vector<Vec3> rest;
  std::string trace;
  if (options.writeTrace) {
    rest.resize(positions.size());
    must(world.copyRestPositions(sheet, rest));
    trace = std::string(kTraceColumns) + "\n";
  }
  std::vector<Image> strip;
  size_t nextPanel = 0;
  uint64_t topology = world.topologyVersion(sheet);
  for (int64_t k = 0; k < scene.steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const Status s = world.step(scene.dt);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const StepRecord step = recorder.record(world, ms, s);
    if (!s.ok()) break;
    if (const uint64_t now = world.topologyVersion(sheet); now != topology) {  // refined: new particles, triangles
      topology = now;
      positions.resize(world.particleCount(sheet));
      triangles.resize(world.triangleCount(sheet));
      must(world.copyTriangles(sheet, triangles));
      if (options.writeTrace) {
        rest.resize(positions.size());
        must(world.copyRestPositions(sheet, rest));
      }
    }
    if (options.writeTrace) {
      const SheetMeasures& now = step.measures;
      const auto [a, b] = now.mostStrainedEdge;  // {0, 0} when no edge is strained at all
      const Vec3 ra = rest[a], rb = rest[b];
      char row[512];
      std::snprintf(row, sizeof row, "%lld,%.9g,%.6g,%d,%.9g,%.9g,%.9g,%u,%u,%.9g,%.9g,%.9g,%.9g,%lld,%.9g,%lld\n",
                    static_cast<long long>(k + 1), world.time(), ms,
                    step.profile.substeps, now.kineticEnergy, step.mechanicalEnergyGain, now.maxEdgeStrain, a, b,
                    now.mostStrainedEdgeStrain, 0.5 * (ra.x + rb.x), 0.5 * (ra.y + rb.y), 0.5 * (ra.z + rb.z),
                    static_cast<long long>(step.selfIntersections), now.penetration,
                    static_cast<long long>(step.profile.strainCapPasses));
      trace += row;
    }
    if (options.writeObj) {
      must(world.copyPositions(sheet, positions));
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05lld.obj", static_cast<long long>(k + 1));
      writeObj(*options.out / "frames" / name, positions, triangles);
    }
    if (options.pngEvery > 0 && (k + 1) % options.pngEvery == 0) {
      must(world.copyPositions(sheet, positions));
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05lld.png", static_cast<long long>(k + 1));
      if (!renderPng(*options.out / "frames" / name, positions, triangles, boxesAt(scene, world.time())))
        throw SceneError((*options.out / "frames" / name).string() + ": cannot write");
    }
    // A panel once the run reaches each requested time (or at the last step).
    while (nextPanel < options.pngAt.size() && (world.time() >= options.pngAt[nextPanel] - 0.5 * scene.dt || k + 1 == scene.steps)) {
      must(world.copyPositions(sheet, positions));
      strip.push_back(renderImage(positions, triangles, boxesAt(scene, world.time())));
      ++nextPanel;
    }
    if (options.progress) options.progress(k + 1, scene.steps);
  }
  const Metrics m = recorder.finish(world);

  if (options.out) {
    if (options.writePng) {
      must(world.copyPositions(sheet, positions));
      if (!renderPng(*options.out / "final.png", positions, triangles, boxesAt(scene, world.time())))
        throw SceneError((*options.out / "final.png").string() + ": cannot write");
    }
    if (!strip.empty() && !writePng(*options.out / "strip.png", strip))
      throw SceneError((*options.out / "strip.png").string() + ": cannot write");
    if (options.writeTrace) writeFileAtomically(*options.out / "trace.csv", trace);
    writeFileAtomically(*options.out / "metrics.json", metricsToJson(m));
  }
  return m;
}

std::string metricsToJson(const Metrics& m) {
  nlohmann::ordered_json j;
  j["scene"] = m.scene;
  j["particles"] = m.particles;
  j["edges"] = m.edges;
  j["stencils"] = m.stencils;
  j["colours"] = {{"stretch", m.stretchColours}, {"bend", m.bendColours}};
  j["threads"] = m.threads;
  j["steps"] = m.steps;
  j["substeps"] = m.substeps;
  j["iterations"] = m.iterations;
  j["method"] = m.method;
  j["global_solve"] = m.globalSolve;
  j["global_factorizations"] = m.globalFactorizations;
  j["ms_per_step"] = m.msPerStep;
  j["mean_ms_per_step"] = m.meanMsPerStep;
  j["strain_cap_passes"] = m.strainCapPasses;
  j["self_collision_ms_per_step"] = m.selfCollisionMsPerStep;
  j["finite"] = m.finite;
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
  j["max_edge_strain"] = number(m.maxEdgeStrain);
  j["rms_edge_strain"] = number(m.rmsEdgeStrain);
  j["bending_energy"] = number(m.bendingEnergy);
  j["kinetic_energy_j"] = number(m.kineticEnergy);
  j["total_energy_j"] = number(m.totalEnergy);
  j["initial_total_energy_j"] = number(m.initialTotalEnergy);
  j["max_mechanical_energy_gain_j"] = number(m.maxMechanicalEnergyGain);
  j["max_kinetic_energy_j"] = number(m.maxKineticEnergy);
  j["peak_edge_strain"] = number(m.peakEdgeStrain);
  j["max_penetration_m"] = number(m.maxPenetration);
  j["max_speed_m_per_s"] = number(m.maxSpeed);
  j["angular_momentum"] = {m.angularMomentum.x, m.angularMomentum.y, m.angularMomentum.z};
  j["fold_angle_deg"] = m.foldAngleDeg ? number(*m.foldAngleDeg) : nullptr;
  j["max_fold_angle_deg"] = m.maxFoldAngleDeg ? number(*m.maxFoldAngleDeg) : nullptr;
  j["crease_offset_m"] = m.creaseOffset ? number(*m.creaseOffset) : nullptr;
  j["self_intersections"] = m.selfIntersections;
  j["max_self_intersections"] = m.maxSelfIntersections;
  j["sleeping_sheets"] = m.sleepingSheets;
  j["asleep_steps"] = m.asleepSteps;
  j["max_drop_m"] = number(m.maxDrop);
  j["max_plastic_curvature"] = number(m.maxPlasticCurvature);
  j["max_damage"] = number(m.maxDamage);
  j["plastic_stencils"] = m.plasticStencils;
  j["refinements"] = m.refinements;
  j["particles_end"] = m.particlesEnd;
  j["state_hash"] = hashToHex(m.stateHash);
  if (!m.error.empty()) j["error"] = m.error;
  return j.dump(2) + "\n";
}

}  // namespace crease
