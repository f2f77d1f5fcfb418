#include "tools/stress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace crease {

namespace {

using Json = nlohmann::ordered_json;

std::string number(double v, const char* format = "%.3g") {
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// The fastest a keyframed offset moves between two keys, m/s.
double fastestKey(const std::vector<Keyframe>& keys) {
  double v = 0;
  for (size_t k = 1; k < keys.size(); ++k) {
    const double dt = double(keys[k].time) - double(keys[k - 1].time);
    const Vec3 a = keys[k - 1].offset, b = keys[k].offset;
    const double d = std::sqrt(double(b.x - a.x) * (b.x - a.x) + double(b.y - a.y) * (b.y - a.y) +
                               double(b.z - a.z) * (b.z - a.z));
    if (d > 0) v = std::max(v, dt > 0 ? d / dt : INFINITY);
  }
  return v;
}

// splitmix64: the same numbers on every platform (std's distributions are not specified).
struct Random {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * double(next() >> 11) * 0x1.0p-53; }
  double logUniform(double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); }
  int integer(int lo, int hi) { return lo + int(next() % uint64_t(hi - lo + 1)); }
  bool chance(double p) { return uniform(0, 1) < p; }
};

}  // namespace

std::vector<StressRow> loadStressSuite(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw SceneError(file.string() + ": cannot read the stress suite");
  Json doc;
  try {
    doc = Json::parse(in);
  } catch (const Json::exception& e) {
    throw SceneError(file.string() + ": malformed JSON: " + e.what());
  }
  const auto fail = [&](size_t k, const std::string& what) {
    throw SceneError(file.string() + ": rows[" + std::to_string(k) + "]: " + what);
  };
  if (!doc.is_object() || !doc.contains("rows") || !doc["rows"].is_array()) throw SceneError(file.string() + ": needs rows");
  std::vector<StressRow> rows;
  for (size_t k = 0; k < doc["rows"].size(); ++k) {
    const Json& r = doc["rows"][k];
    if (!r.is_object()) fail(k, "must be an object");
    for (const auto& item : r.items())
      if (item.key() != "name" && item.key() != "scene" && item.key() != "set" && item.key() != "max_edge_strain" &&
          item.key() != "peak_edge_strain" && item.key() != "rms_edge_strain" && item.key() != "known_failure")
        fail(k, item.key() +
                    ": unknown field (known here: name, scene, set, max_edge_strain, peak_edge_strain, rms_edge_strain, "
                    "known_failure)");
    if (!r.contains("name") || !r["name"].is_string() || !r.contains("scene") || !r["scene"].is_string())
      fail(k, "needs a name and a scene (strings)");
    StressRow row;
    row.name = r["name"];
    row.scene = file.parent_path() / r["scene"].get<std::string>();
    if (r.contains("set")) {
      if (!r["set"].is_array()) fail(k, "set: must be an array of key.path=value strings");
      for (const Json& s : r["set"]) {
        if (!s.is_string()) fail(k, "set: must be an array of key.path=value strings");
        row.overrides.push_back(s);
      }
    }
    if (r.contains("known_failure")) {
      if (!r["known_failure"].is_string() || r["known_failure"].get<std::string>().empty())
        fail(k, "known_failure: must be a non-empty string (why the default method fails)");
      row.knownFailure = r["known_failure"];
    }
    for (const auto& [key, limit] : {std::pair{"max_edge_strain", &row.limits.maxEdgeStrain},
                                     std::pair{"peak_edge_strain", &row.limits.peakEdgeStrain},
                                     std::pair{"rms_edge_strain", &row.limits.rmsEdgeStrain}}) {
      if (!r.contains(key)) continue;
      if (!r[key].is_number() || !(r[key].get<double>() > 0)) fail(k, std::string(key) + ": must be a positive number");
      *limit = r[key];
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<std::string> stressFailures(const Scene& scene, const Metrics& m, const StressLimits& limits) {
  std::vector<std::string> out;
  if (!m.finite) {
    out.push_back("non-finite (" + m.error + ")");
    return out;
  }
  const float thickness = scene.sheet.material.thickness;
  if (m.maxPenetration > thickness) out.push_back("inside a box or collider by " + number(m.maxPenetration * 1e3) + " mm");
  if (limits.selfIntersections && (scene.sheet.systems & kSystemSelfCollision) && m.maxSelfIntersections > 0)
    out.push_back(std::to_string(m.maxSelfIntersections) + " intersecting triangle pairs");

  // Energy scales: the sheet's mass M (lumped, with its mass scale), gravity g, rest diagonal L.
  const auto& x = scene.sheet.positions;
  double mass = 0;
  for (const auto& t : scene.sheet.triangles) {
    const Vec3 a = x[t[0]], b = x[t[1]], c = x[t[2]];
    const double ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z, vx = c.x - a.x, vy = c.y - a.y, vz = c.z - a.z;
    const double cx = uy * vz - uz * vy, cy = uz * vx - ux * vz, cz = ux * vy - uy * vx;
    const double third = std::sqrt(cx * cx + cy * cy + cz * cz) / 6.0 * scene.sheet.material.density;
    for (uint32_t v : t) mass += third * (scene.sheet.massScale.empty() ? 1.0 : scene.sheet.massScale[v]);
  }
  Vec3 lo = x.empty() ? Vec3{} : x[0], hi = lo;
  for (const Vec3& p : x) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const double diagonal = std::sqrt(double(hi.x - lo.x) * (hi.x - lo.x) + double(hi.y - lo.y) * (hi.y - lo.y) +
                                    double(hi.z - lo.z) * (hi.z - lo.z));
  const Vec3 gv = scene.gravity;
  const double g = std::sqrt(double(gv.x) * gv.x + double(gv.y) * gv.y + double(gv.z) * gv.z);
  // What drivers may put in: a handle or box moving at v gives what it hits at most 2 v (an
  // elastic bounce), and lifting the sheet by the farthest key offset D costs M g D.
  double drive = 0, reach = 0;
  const auto farthest = [](const std::vector<Keyframe>& keys) {
    double d = 0;
    for (const Keyframe& k : keys)
      d = std::max(d, std::sqrt(double(k.offset.x) * k.offset.x + double(k.offset.y) * k.offset.y +
                                double(k.offset.z) * k.offset.z));
    return d;
  };
  for (const SceneHandle& h : scene.handles) drive = std::max(drive, fastestKey(h.keys)), reach = std::max(reach, farthest(h.keys));
  for (const BoxDesc& b : scene.boxes) drive = std::max(drive, fastestKey(b.keys)), reach = std::max(reach, farthest(b.keys));
  const double allowed = 0.01 * mass * g * diagonal + 0.5 * mass * (2 * drive) * (2 * drive) + mass * g * reach;
  if (m.maxMechanicalEnergyGain > allowed)
    out.push_back("energy +" + number(m.maxMechanicalEnergyGain) + " J (allowed " + number(allowed) + ")");
  if (m.maxEdgeStrain > limits.maxEdgeStrain)
    out.push_back("end strain " + number(m.maxEdgeStrain) + " (> " + number(limits.maxEdgeStrain) + ")");
  if (m.peakEdgeStrain > limits.peakEdgeStrain)
    out.push_back("peak strain " + number(m.peakEdgeStrain) + " (> " + number(limits.peakEdgeStrain) + ")");
  if (m.rmsEdgeStrain > limits.rmsEdgeStrain)
    out.push_back("RMS strain " + number(m.rmsEdgeStrain) + " (> " + number(limits.rmsEdgeStrain) + ")");
  return out;
}

std::string joinFailures(const std::vector<std::string>& failures) {
  std::string s;
  for (const auto& f : failures) s += (s.empty() ? "" : "; ") + f;
  return s;
}

StressOutcome runStress(const Scene& scene, const StressLimits& limits, const RunOptions& options) {
  StressOutcome out;
  out.metrics = runScene(scene, options);
  out.failures = stressFailures(scene, out.metrics, limits);
  out.survival = stressFailures(scene, out.metrics, kSurvivalLimits);
  return out;
}

StressOutcome runStress(const std::filesystem::path& scene, std::vector<std::string> overrides, const std::string& method,
                        const StressLimits& limits, const RunOptions& options) {
  // "METHOD+nocap": without the strain cap; "METHOD+nochebyshev": without Chebyshev
  // acceleration. Either may come first.
  std::string name = method;
  for (bool more = true; more;) {
    more = false;
    for (const auto& [tail, setting] :
         {std::pair<std::string, std::string>{"+nocap", "solver.strain_cap=0"},
          {"+nochebyshev", "solver.chebyshev_rho=0"}})
      if (name.size() > tail.size() && name.ends_with(tail)) {
        name.resize(name.size() - tail.size());
        overrides.push_back(setting);
        more = true;
      }
  }
  if (!name.empty()) overrides.push_back("solver.method=" + name);
  return runStress(loadScene(scene, overrides), limits, options);
}

std::string randomSceneJson(uint64_t seed, bool strainCap, bool chebyshev) {
  Random r{seed};
  Json s;
  s["name"] = "random_" + std::to_string(seed);
  const double sx = r.uniform(0.05, 0.3), sz = r.uniform(0.05, 0.3), y = r.uniform(0.05, 0.6);
  const char* patterns[] = {"regular", "alternating", "equilateral"};
  Json sheet;
  sheet["grid"] = {{"size", {sx, sz}},
                   {"resolution", {r.integer(3, 24), r.integer(3, 24)}},
                   {"pattern", patterns[r.integer(0, 2)]},
                   {"origin", {r.uniform(-0.1, 0.1), y, r.uniform(-0.1, 0.1)}}};
  Json material = {{"density", r.uniform(0.02, 0.3)},
                   {"bending_stiffness", r.logUniform(3e-7, 3e-1)},
                   {"stretch_compliance", r.chance(0.6) ? 0.0 : r.logUniform(1e-4, 1.0)},
                   {"friction", r.uniform(0.0, 1.0)},
                   {"yield_curvature", r.logUniform(1.0, 100.0)},
                   {"weakening", r.uniform(0.0, 2.0)}};
  sheet["material"] = material;
  Json systems = Json::array();
  if (r.chance(0.9)) systems.push_back("stretch");
  if (r.chance(0.9)) systems.push_back("bend");
  if (r.chance(0.3)) systems.push_back("plasticity");
  if (r.chance(0.3)) systems.push_back("damage");
  if (r.chance(0.3)) {
    systems.push_back("self_collision");
    // Half of them with edge-edge pairs too: chosen by the seed's parity, not by a draw, so
    // every other scene keeps the draws it had.
    if (seed % 2 == 1) systems.push_back("self_collision_edges");
  }
  const int boxes = r.integer(0, 3);
  if (boxes > 0) systems.push_back("box_collision");
  sheet["systems"] = systems;
  // A fifth of the inextensible sheets refine (sheet.refine), chosen by the seed, not a draw.
  if (seed % 5 == 2 && material["stretch_compliance"] == 0.0) sheet["refine"] = {{"enabled", true}};
  s["sheet"] = sheet;

  const char* corners[] = {"top-left", "top-right", "bottom-left", "bottom-right"};
  Json pins = Json::array();
  const int pinned = r.integer(0, 3), first = r.integer(0, 3);
  for (int k = 0; k < pinned; ++k) pins.push_back({{"corner", corners[(first + k) % 4]}});
  s["pins"] = pins;
  if (r.chance(0.3)) {
    const double t = r.uniform(0.05, 0.5);
    Json handle = {{"corner", corners[(first + pinned) % 4]},
                   {"keys", {{{"t", 0}, {"offset", {0, 0, 0}}},
                             {{"t", t}, {"offset", {r.uniform(-0.1, 0.1), r.uniform(0.0, 0.15), r.uniform(-0.1, 0.1)}}}}}};
    if (r.chance(0.5)) handle["release"] = t + r.uniform(0.0, 0.3);
    s["handles"] = Json::array({handle});
  }
  // Boxes start clear of the sheet and never overlap one another, at the start or at the
  // end of their keys: a particle in the overlap of two boxes has no face of either to go
  // to, and a sheet that starts inside a box is pushed out with energy the scene never had.
  using Aabb = std::array<double, 6>;  // min x, y, z, max x, y, z
  const auto overlap = [](const Aabb& a, const Aabb& b) {
    return a[0] < b[3] && b[0] < a[3] && a[1] < b[4] && b[1] < a[4] && a[2] < b[5] && b[2] < a[5];
  };
  const Vec3 o = {float(sheet["grid"]["origin"][0]), float(y), float(sheet["grid"]["origin"][2])};
  const Aabb sheetBox = {o.x - 0.01, y - 0.01, o.z - 0.01, o.x + sx + 0.01, y + 0.01, o.z + sz + 0.01};
  std::vector<Aabb> taken;
  Json boxList = Json::array();
  for (int k = 0; k < boxes; ++k) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      Aabb start, end;
      Json box;
      if (k == 0 && r.chance(0.6)) {  // a floor
        const double top = y - r.uniform(0.02, 0.5);
        start = end = {-1, top - 0.1, -1, 1, top, 1};
      } else {
        const double cx = r.uniform(-0.1, 0.3), cy = y - r.uniform(-0.05, 0.3), cz = r.uniform(-0.1, 0.3);
        const double hx = r.uniform(0.005, 0.1), hy = r.uniform(0.005, 0.1), hz = r.uniform(0.005, 0.1);
        start = end = {cx - hx, cy - hy, cz - hz, cx + hx, cy + hy, cz + hz};
        if (r.chance(0.5)) {
          const double t0 = r.uniform(0.0, 0.3), span = r.logUniform(0.005, 0.5);
          const double d[3] = {r.uniform(-0.25, 0.25), r.uniform(-0.25, 0.25), r.uniform(-0.25, 0.25)};
          box["keys"] = {{{"t", t0}, {"offset", {0, 0, 0}}}, {{"t", t0 + span}, {"offset", {d[0], d[1], d[2]}}}};
          for (int a = 0; a < 3; ++a) end[a] += d[a], end[a + 3] += d[a];
        }
      }
      if (overlap(start, sheetBox) ||
          std::any_of(taken.begin(), taken.end(), [&](const Aabb& t) { return overlap(start, t) || overlap(end, t); }))
        continue;
      taken.push_back(start);
      if (end != start) taken.push_back(end);
      box["min"] = {start[0], start[1], start[2]};
      box["max"] = {start[3], start[4], start[5]};
      box["friction"] = r.uniform(0.0, 1.0);
      boxList.push_back(box);
      break;
    }
  }
  s["boxes"] = boxList;
  const double steps[] = {1.0 / 240, 1.0 / 120, 1.0 / 60, 1.0 / 30, 1.0 / 10};
  const double dt = steps[r.integer(0, 4)];
  const char* methods[] = {"colored-gs", "serial-gs", "jacobi", "pbd"};
  s["solver"] = {{"dt", dt},
                 {"substeps", r.integer(1, 4)},
                 {"iterations", r.integer(1, 30)},
                 {"method", methods[r.integer(0, 3)]},
                 {"damping", r.chance(0.5) ? 0.0 : r.uniform(0.0, 5.0)}};
  if (!strainCap) s["solver"]["strain_cap"] = 0;
  if (!chebyshev) s["solver"]["chebyshev_rho"] = 0;
  s["duration"] = dt * r.integer(10, 40);
  return s.dump(2) + "\n";
}

}  // namespace crease
