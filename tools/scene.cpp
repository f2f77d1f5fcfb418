#include "tools/scene.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "tools/obj_loader.hpp"
#include "tools/scene_field.hpp"

namespace crease {
namespace {

using scene_field::Field;
using scene_field::Json;

// The names the scene and the command line give the solver's methods and global solves.
constexpr std::pair<const char*, SolverMethod> kMethods[] = {{"colored-gs", SolverMethod::kColoredGaussSeidel},
                                                             {"serial-gs", SolverMethod::kSerialGaussSeidel},
                                                             {"jacobi", SolverMethod::kJacobi},
                                                             {"pbd", SolverMethod::kPbd}};
constexpr std::pair<const char*, GlobalSolve> kGlobalSolves[] = {{"direct", GlobalSolve::kDirect},
                                                                 {"off", GlobalSolve::kOff}};

// The value named by the field's string among `named`, or an error listing the names.
template <class T, size_t N>
T parseName(const Field& f, const std::pair<const char*, T> (&named)[N], const char* what) {
  const std::string name = f.string();
  std::string known;
  for (const auto& [n, value] : named) {
    if (name == n) return value;
    known += std::string(known.empty() ? "" : ", ") + n;
  }
  f.fail("unknown " + std::string(what) + " '" + name + "' (known: " + known + ")");
}

std::string lineColumn(const std::string& text, size_t byte) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// `key.path=value`: value parsed as JSON, else taken as a string. Creates missing objects.
void applyOverride(Json& doc, const std::string& assignment, const std::string& file) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw SceneError(file + ": --set '" + assignment + "' must be key.path=value");
  const std::string path = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  Json value = Json::parse(text, nullptr, false);
  if (value.is_discarded()) value = text;
  Json* node = &doc;
  std::stringstream parts(path);
  std::string part, walked;
  std::vector<std::string> keys;
  while (std::getline(parts, part, '.')) keys.push_back(part);
  for (size_t k = 0; k < keys.size(); ++k) {
    const std::string& key = keys[k];
    if (key.empty()) throw SceneError(file + ": --set '" + path + "' has an empty key");
    walked += (walked.empty() ? "" : ".") + key;
    const bool last = k + 1 == keys.size();
    if (node->is_array()) {
      size_t index = 0;
      const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), index);
      if (ec != std::errc() || end != key.data() + key.size() || index >= node->size())
        throw SceneError(file + ": --set " + walked + ": no such array element");
      node = &(*node)[index];
    } else {
      if (node->is_null()) *node = Json::object();
      if (!node->is_object()) throw SceneError(file + ": --set " + walked + ": the parent is not an object");
      node = &(*node)[key];
    }
    if (last) *node = value;
  }
}

Material preset(const Field& f) {
  const std::string name = f.string();
  if (name == "paper80") return Material{};  // 80 g/m^2 office paper (DESIGN 1.6)
  if (name == "letter_paper_crumple") {      // Narain, Pfaff, O'Brien 2013's crumpling paper
    Material m;
    m.yieldCurvature = 200.0f;
    m.weakening = 2.0f;
    return m;
  }
  f.fail("unknown material preset '" + name + "' (known: paper80, letter_paper_crumple)");
}

Material parseMaterial(const Field& f) {
  f.object({"preset", "density", "bending_stiffness", "stretch_compliance", "yield_curvature", "weakening", "friction",
            "thickness", "collision_thickness"});
  Material m = f.has("preset") ? preset(f["preset"]) : Material{};
  if (f.has("density")) m.density = float(f["density"].positive());
  if (f.has("bending_stiffness")) m.bendingStiffness = float(f["bending_stiffness"].nonNegative());
  if (f.has("stretch_compliance")) m.stretchCompliance = float(f["stretch_compliance"].nonNegative());
  if (f.has("yield_curvature")) m.yieldCurvature = float(f["yield_curvature"].positive());
  if (f.has("weakening")) m.weakening = float(f["weakening"].nonNegative());
  if (f.has("friction")) m.friction = float(f["friction"].nonNegative());
  if (f.has("thickness")) m.thickness = float(f["thickness"].positive());
  // 0, as in Material, asks for the default: a quarter of the mean edge length.
  if (f.has("collision_thickness")) m.collisionThickness = float(f["collision_thickness"].nonNegative());
  return m;
}

GridDesc parseGrid(const Field& f) {
  f.object({"size", "resolution", "pattern", "origin", "dome"});
  GridDesc g;
  if (f.has("size")) {
    const Field s = f["size"];
    s.arraySize(2, 2);
    g.sizeX = float(s.at(0).positive());
    g.sizeZ = float(s.at(1).positive());
  }
  if (f.has("resolution")) {
    const Field r = f["resolution"];
    r.arraySize(2, 2);
    g.resolutionX = int(r.at(0).integer(2, 1 << 20));
    g.resolutionZ = int(r.at(1).integer(2, 1 << 20));
  }
  if (f.has("pattern")) {
    const std::string p = f["pattern"].string();
    if (p == "regular") g.pattern = GridPattern::kRegular;
    else if (p == "alternating") g.pattern = GridPattern::kAlternating;
    else if (p == "equilateral") g.pattern = GridPattern::kEquilateral;
    else f["pattern"].fail("unknown pattern '" + p + "' (known: regular, alternating, equilateral)");
  }
  if (f.has("origin")) g.origin = f["origin"].vec3();
  if (f.has("dome")) g.dome = float(f["dome"].number());
  return g;
}

uint32_t systemFlag(const Field& f) {
  const std::string s = f.string();
  if (s == "stretch") return kSystemStretch;
  if (s == "bend") return kSystemBend;
  if (s == "box_collision") return kSystemBoxCollision;
  if (s == "plasticity") return kSystemPlasticity;
  if (s == "damage") return kSystemDamage;
  if (s == "self_collision") return kSystemSelfCollision;
  if (s == "self_collision_edges") return kSystemSelfCollisionEdges;
  f.fail("unknown system '" + s +
         "' (known: stretch, bend, plasticity, damage, box_collision, self_collision, self_collision_edges)");
}

std::vector<Keyframe> parseKeys(const Field& f) {
  const size_t n = f.arraySize(1, 100000);
  std::vector<Keyframe> keys;
  for (size_t k = 0; k < n; ++k) {
    const Field key = f.at(k);
    key.object({"t", "offset"});
    if (!key.has("t") || !key.has("offset")) key.fail("a key needs both t and offset");
    Keyframe kf{float(key["t"].nonNegative()), key["offset"].vec3()};
    if (!keys.empty() && kf.time < keys.back().time) key["t"].fail("keys must be in time order");
    keys.push_back(kf);
  }
  return keys;
}

// One entry of `colliders`: its shape's fields and no others, a mesh from an OBJ file beside
// the scene (moved by `offset`). Sizes and meshes are checked by World::addCollider.
ColliderDesc parseCollider(const Field& c, const std::filesystem::path& file, size_t maxVertices) {
  c.object({"shape", "center", "radius", "a", "b", "point", "normal", "obj", "offset", "friction", "keys"});
  if (!c.has("shape")) c.fail("a collider needs a shape (sphere, capsule, plane or mesh)");
  const std::string shape = c["shape"].string();
  struct Kind {
    const char* name;
    ColliderShape shape;
    std::vector<const char*> needs;
  };
  const Kind kinds[] = {{"sphere", ColliderShape::kSphere, {"center", "radius"}},
                        {"capsule", ColliderShape::kCapsule, {"a", "b", "radius"}},
                        {"plane", ColliderShape::kPlane, {"point", "normal"}},
                        {"mesh", ColliderShape::kMesh, {"obj"}}};
  const Kind* kind = nullptr;
  for (const Kind& k : kinds)
    if (shape == k.name) kind = &k;
  if (!kind) c["shape"].fail("unknown shape '" + shape + "' (known: sphere, capsule, plane, mesh)");
  for (const char* key : {"center", "radius", "a", "b", "point", "normal", "obj", "offset"}) {
    const bool needed = std::any_of(kind->needs.begin(), kind->needs.end(), [&](const char* n) { return std::string(n) == key; });
    const bool optional = std::string(key) == "offset" && kind->shape == ColliderShape::kMesh;
    if (needed && !c.has(key)) c.fail(std::string("a ") + kind->name + " needs " + key);
    if (!needed && !optional && c.has(key)) c[key].fail(std::string("is not a field of a ") + kind->name);
  }
  ColliderDesc d;
  d.shape = kind->shape;
  if (c.has("center")) d.center = c["center"].vec3();
  if (c.has("radius")) d.radius = float(c["radius"].positive());
  if (c.has("a")) d.a = c["a"].vec3();
  if (c.has("b")) d.b = c["b"].vec3();
  if (c.has("point")) d.point = c["point"].vec3();
  if (c.has("normal")) {
    d.normal = c["normal"].vec3();
    if (d.normal.x == 0 && d.normal.y == 0 && d.normal.z == 0) c["normal"].fail("must not be zero");
  }
  if (c.has("obj")) {
    const std::string rel = c["obj"].string();
    if (rel.empty()) c["obj"].fail("must name an OBJ file");
    ObjMesh mesh = loadObj(file.parent_path() / rel, maxVertices);
    const Vec3 offset = c.has("offset") ? c["offset"].vec3() : Vec3{};
    for (Vec3& v : mesh.positions) v = {v.x + offset.x, v.y + offset.y, v.z + offset.z};
    d.vertices = std::move(mesh.positions);
    d.triangles = std::move(mesh.triangles);
  }
  if (c.has("friction")) d.friction = float(c["friction"].nonNegative());
  if (c.has("keys")) d.keys = parseKeys(c["keys"]);
  return d;
}

// The particles a pin or handle selects: a corner, explicit indices, a region of the rest
// sheet, the first columns of every row of a generated grid, or its first rows.
std::vector<uint32_t> parseSelection(const Field& f, const Scene& scene, const std::vector<uint32_t>& rowStart) {
  const auto& pos = scene.sheet.positions;
  const int given = int(f.has("corner")) + int(f.has("particles")) + int(f.has("region")) +
                    int(f.has("first_columns")) + int(f.has("first_rows"));
  if (given != 1) f.fail("needs exactly one of corner, particles, region, first_columns, first_rows");
  std::vector<uint32_t> out;
  if (f.has("corner")) {
    const Field c = f["corner"];
    const std::string name = c.string();
    float xmin = INFINITY, xmax = -INFINITY, zmin = INFINITY, zmax = -INFINITY;
    for (const Vec3& p : pos) {
      xmin = std::min(xmin, p.x), xmax = std::max(xmax, p.x);
      zmin = std::min(zmin, p.z), zmax = std::max(zmax, p.z);
    }
    float cx, cz;
    if (name == "top-left") cx = xmin, cz = zmax;
    else if (name == "top-right") cx = xmax, cz = zmax;
    else if (name == "bottom-left") cx = xmin, cz = zmin;
    else if (name == "bottom-right") cx = xmax, cz = zmin;
    else c.fail("unknown corner '" + name + "' (known: top-left, top-right, bottom-left, bottom-right)");
    uint32_t best = 0;
    float bestD = INFINITY;
    for (uint32_t i = 0; i < pos.size(); ++i) {
      const float d = (pos[i].x - cx) * (pos[i].x - cx) + (pos[i].z - cz) * (pos[i].z - cz);
      if (d < bestD) bestD = d, best = i;
    }
    out.push_back(best);
  } else if (f.has("particles")) {
    const Field list = f["particles"];
    const size_t n = list.arraySize(1, pos.size());
    for (size_t k = 0; k < n; ++k) out.push_back(uint32_t(list.at(k).integer(0, int64_t(pos.size()) - 1)));
  } else if (f.has("region")) {
    const Field r = f["region"];
    r.object({"min", "max"});
    if (!r.has("min") || !r.has("max")) r.fail("a region needs min and max");
    const Vec3 lo = r["min"].vec3(), hi = r["max"].vec3();
    if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z) r.fail("min exceeds max");
    for (uint32_t i = 0; i < pos.size(); ++i) {
      const Vec3& p = pos[i];
      if (p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z) out.push_back(i);
    }
    if (out.empty()) r.fail("selects no particle");
  } else if (f.has("first_columns")) {
    const Field c = f["first_columns"];
    if (rowStart.empty()) c.fail("needs a generated grid sheet");
    const int64_t columns = c.integer(1, 1 << 20);
    for (size_t row = 0; row + 1 < rowStart.size(); ++row)
      for (uint32_t i = rowStart[row]; i < rowStart[row + 1] && int64_t(i - rowStart[row]) < columns; ++i)
        out.push_back(i);
  } else {
    const Field c = f["first_rows"];
    if (rowStart.empty()) c.fail("needs a generated grid sheet");
    const size_t rows = size_t(c.integer(1, int64_t(rowStart.size()) - 1));
    for (uint32_t i = 0; i < rowStart[rows]; ++i) out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// sheet.refine, for the sheet parsed so far (its particles and material).
RefineDesc parseRefine(const Field& r, const SheetDesc& sheet, size_t maxParticles) {
  r.object({"enabled", "max_particles", "min_edge", "max_splits_per_step"});
  RefineDesc refine;
  if (r.has("enabled")) refine.enabled = r["enabled"].boolean();
  const size_t own = sheet.positions.size();
  if (r.has("max_particles")) {
    refine.maxParticles = uint32_t(r["max_particles"].integer(1, int64_t(maxParticles)));
    if (refine.maxParticles < own)
      r["max_particles"].fail("must be at least the sheet's own " + std::to_string(own) + " particles (got " +
                              std::to_string(refine.maxParticles) + ")");
  }
  if (r.has("min_edge")) refine.minEdge = float(r["min_edge"].positive());
  if (r.has("max_splits_per_step")) refine.maxSplitsPerStep = uint32_t(r["max_splits_per_step"].integer(1, 1 << 20));
  if (refine.enabled && sheet.material.stretchCompliance > 0)
    r.fail("needs an inextensible sheet (sheet.material.stretch_compliance 0)");
  return refine;
}

void parseSolver(const Field& s, Scene& scene) {
  s.object({"dt", "substeps", "iterations", "method", "damping", "vectorize", "relaxation", "strain_cap",
            "chebyshev_rho", "global", "global_stiffness"});
  if (s.has("relaxation")) {
    const double omega = s["relaxation"].positive();
    if (omega >= 2) s["relaxation"].fail("must be below 2");
    scene.solver.relaxation = float(omega);
  }
  if (s.has("vectorize")) scene.solver.vectorize = s["vectorize"].boolean();
  if (s.has("dt")) scene.dt = float(s["dt"].positive());
  if (s.has("substeps")) scene.solver.substeps = int(s["substeps"].integer(1, 100000));
  if (s.has("iterations")) scene.solver.iterations = int(s["iterations"].integer(1, 100000));
  if (s.has("strain_cap")) scene.solver.strainCap = float(s["strain_cap"].nonNegativeBelow(1));
  if (s.has("chebyshev_rho")) scene.solver.chebyshevRho = float(s["chebyshev_rho"].nonNegativeBelow(1));
  if (s.has("damping")) scene.solver.damping = float(s["damping"].nonNegative());
  if (s.has("global_stiffness")) scene.solver.globalStiffness = float(s["global_stiffness"].positive());
  if (s.has("global")) scene.solver.global = parseName(s["global"], kGlobalSolves, "global solve");
  if (s.has("method")) scene.solver.method = parseName(s["method"], kMethods, "method");
  if (scene.solver.global != GlobalSolve::kOff && scene.solver.method == SolverMethod::kPbd)
    s["global"].fail("must be \"off\" with method pbd (plain PBD has no compliance for it to honour)");
}

Scene parseDocument(const Json& doc, const std::filesystem::path& file, size_t maxParticles) {
  const std::string fileName = file.string();
  const Field root{doc, "", fileName};
  root.object({"name", "duration", "gravity", "sheet", "mass_scale", "pins", "handles", "boxes", "colliders", "solver",
               "probe"});
  Scene scene;
  scene.file = file;
  scene.name = root.has("name") ? root["name"].string() : file.stem().string();
  if (scene.name.empty() || scene.name.find('/') != std::string::npos || scene.name == "." || scene.name == "..")
    throw SceneError(fileName + ": name: must be a non-empty name without '/' (got '" + scene.name + "')");
  if (root.has("duration")) scene.duration = root["duration"].positive();
  if (root.has("gravity")) scene.gravity = root["gravity"].vec3();

  if (!root.has("sheet")) root.fail("needs a sheet");
  const Field sheet = root["sheet"];
  sheet.object({"grid", "mesh", "material", "systems", "sleep", "refine"});
  if (sheet.has("sleep")) scene.sheet.sleep = sheet["sleep"].boolean();
  if (sheet.has("grid") == sheet.has("mesh")) sheet.fail("needs exactly one of grid and mesh");
  std::vector<uint32_t> rowStart;
  if (sheet.has("grid")) {
    const GridDesc g = parseGrid(sheet["grid"]);
    const uint64_t count = gridParticleCount(g);
    if (count > maxParticles)
      sheet["grid"].fail("has " + std::to_string(count) + " particles, more than the limit of " + std::to_string(maxParticles));
    GridMesh mesh;
    if (Status s = makeGrid(g, &mesh); !s.ok()) sheet["grid"].fail(s.message);
    scene.grid = g;
    scene.sheet.positions = std::move(mesh.positions);
    scene.sheet.triangles = std::move(mesh.triangles);
    rowStart = std::move(mesh.rowStart);
  } else {
    const std::string rel = sheet["mesh"].string();
    if (rel.empty()) sheet["mesh"].fail("must name an OBJ file");
    scene.meshFile = file.parent_path() / rel;
    ObjMesh mesh = loadObj(scene.meshFile, maxParticles);
    scene.sheet.positions = std::move(mesh.positions);
    scene.sheet.triangles = std::move(mesh.triangles);
  }
  if (sheet.has("material")) scene.sheet.material = parseMaterial(sheet["material"]);
  if (sheet.has("refine")) scene.sheet.refine = parseRefine(sheet["refine"], scene.sheet, maxParticles);

  if (root.has("boxes")) {
    const Field boxes = root["boxes"];
    const size_t n = boxes.arraySize(0, 4096);
    for (size_t b = 0; b < n; ++b) {
      const Field box = boxes.at(b);
      box.object({"min", "max", "friction", "keys"});
      if (!box.has("min") || !box.has("max")) box.fail("a box needs min and max");
      BoxDesc d;
      d.min = box["min"].vec3();
      d.max = box["max"].vec3();
      if (d.min.x > d.max.x || d.min.y > d.max.y || d.min.z > d.max.z) box.fail("min exceeds max");
      if (box.has("friction")) d.friction = float(box["friction"].nonNegative());
      if (box.has("keys")) d.keys = parseKeys(box["keys"]);
      scene.boxes.push_back(std::move(d));
    }
  }

  if (root.has("colliders")) {
    const Field colliders = root["colliders"];
    const size_t n = colliders.arraySize(0, 4096);
    for (size_t k = 0; k < n; ++k) scene.colliders.push_back(parseCollider(colliders.at(k), file, maxParticles));
  }

  const bool bodies = !scene.boxes.empty() || !scene.colliders.empty();
  scene.sheet.systems = kSystemStretch | kSystemBend | (bodies ? uint32_t(kSystemBoxCollision) : 0u);
  scene.systems = {"stretch", "bend"};
  if (bodies) scene.systems.push_back("box_collision");
  if (sheet.has("systems")) {
    const Field list = sheet["systems"];
    const size_t n = list.arraySize(0, 16);
    scene.sheet.systems = 0;
    scene.systems.clear();
    for (size_t k = 0; k < n; ++k) {
      const uint32_t flag = systemFlag(list.at(k));
      if (scene.sheet.systems & flag) list.at(k).fail("is listed twice");
      scene.sheet.systems |= flag;
      scene.systems.push_back(list.at(k).string());
    }
    if ((scene.sheet.systems & kSystemSelfCollisionEdges) && !(scene.sheet.systems & kSystemSelfCollision))
      list.fail("self_collision_edges needs self_collision");
    if (bodies && !(scene.sheet.systems & kSystemBoxCollision))
      scene.warnings.push_back(fileName + ": sheet.systems: warning: leaves out box_collision, so the sheet passes through the scene's " +
                               std::to_string(scene.boxes.size()) + " boxes and " + std::to_string(scene.colliders.size()) +
                               " colliders");
  }

  if (root.has("mass_scale")) {  // selected particles' lumped masses times a factor (factors multiply)
    const Field list = root["mass_scale"];
    const size_t n = list.arraySize(0, 4096);
    for (size_t k = 0; k < n; ++k) {
      const Field entry = list.at(k);
      entry.object({"corner", "particles", "region", "first_columns", "first_rows", "factor"});
      if (!entry.has("factor")) entry.fail("needs a factor");
      const double factor = entry["factor"].positive();
      if (factor > 1e6 || factor < 1e-6) entry["factor"].fail("must lie in [1e-6, 1e6]");
      const std::vector<uint32_t> chosen = parseSelection(entry, scene, rowStart);
      if (scene.sheet.massScale.empty()) scene.sheet.massScale.assign(scene.sheet.positions.size(), 1.0f);
      for (uint32_t i : chosen) scene.sheet.massScale[i] *= float(factor);
    }
  }
  if (root.has("pins")) {
    const Field pins = root["pins"];
    const size_t n = pins.arraySize(0, 100000);
    for (size_t k = 0; k < n; ++k) {
      const Field pin = pins.at(k);
      pin.object({"corner", "particles", "region", "first_columns", "first_rows"});
      for (uint32_t i : parseSelection(pin, scene, rowStart)) scene.pins.push_back(i);
      std::sort(scene.pins.begin(), scene.pins.end());  // overlapping selections pin once
      scene.pins.erase(std::unique(scene.pins.begin(), scene.pins.end()), scene.pins.end());
    }
  }
  if (root.has("handles")) {
    const Field handles = root["handles"];
    const size_t n = handles.arraySize(0, 4096);
    std::set<uint32_t> driven;
    for (size_t k = 0; k < n; ++k) {
      const Field h = handles.at(k);
      h.object({"corner", "particles", "region", "first_columns", "first_rows", "keys", "release"});
      SceneHandle handle;
      handle.particles = parseSelection(h, scene, rowStart);
      for (uint32_t i : handle.particles)
        if (!driven.insert(i).second) h.fail("particle " + std::to_string(i) + " is already driven by another handle");
      if (h.has("keys")) handle.keys = parseKeys(h["keys"]);
      if (h.has("release")) handle.release = float(h["release"].nonNegative());
      scene.handles.push_back(std::move(handle));
    }
  }

  if (root.has("solver")) parseSolver(root["solver"], scene);
  const double steps = std::round(scene.duration / double(scene.dt));
  if (steps > 1e7) root.fail("duration / dt gives more than 10,000,000 steps");
  scene.steps = std::max<int64_t>(1, int64_t(steps));

  if (root.has("probe")) {
    const Field p = root["probe"];
    p.object({"fold_line"});
    if (!p.has("fold_line")) p.fail("needs fold_line");
    const Field line = p["fold_line"];
    line.arraySize(2, 2);
    std::array<float, 4> l;
    for (int k = 0; k < 2; ++k) {
      const Field point = line.at(k);
      point.arraySize(2, 2);
      l[2 * k] = float(point.at(0).number());
      l[2 * k + 1] = float(point.at(1).number());
    }
    if (l[0] == l[2] && l[1] == l[3]) line.fail("the two points must differ");
    scene.foldLine = l;
  }
  return scene;
}

}  // namespace

Scene parseScene(const std::string& text, const std::filesystem::path& file, const std::vector<std::string>& overrides,
                 size_t maxParticles) {
  const std::string name = file.string();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw SceneError(name + ": the scene file is empty");
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.byte is one past the offending character.
    std::string what = e.what();
    const size_t colon = what.rfind(": ");
    throw SceneError(name + ": malformed JSON at " + lineColumn(text, e.byte == 0 ? 0 : e.byte - 1) + ": " +
                     (colon == std::string::npos ? what : what.substr(colon + 2)));
  } catch (const Json::exception& e) {  // e.g. a number too large for a double
    throw SceneError(name + ": malformed JSON: " + e.what());
  }
  for (const std::string& o : overrides) applyOverride(doc, o, name);
  return parseDocument(doc, file, maxParticles);
}

Scene loadScene(const std::filesystem::path& file, const std::vector<std::string>& overrides, size_t maxParticles) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw SceneError(file.string() + ": is a directory, not a scene file");
  if (!std::filesystem::is_regular_file(file, ec)) throw SceneError(file.string() + ": no such scene file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SceneError(file.string() + ": cannot read the scene file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parseScene(buffer.str(), file, overrides, maxParticles);
}

SheetId buildWorld(const Scene& scene, World& world) {
  const std::string name = scene.file.string();
  auto check = [&](const Status& s, const std::string& what) {
    if (!s.ok()) throw SceneError(name + ": " + what + ": " + s.message);
  };
  check(world.setGravity(scene.gravity), "gravity");
  check(world.setSolver(scene.solver), "solver");
  SheetId sheet;
  if (Status s = world.addSheet(scene.sheet, &sheet); !s.ok())
    throw SceneError(scene.grid ? name + ": sheet: " + s.message : scene.meshFile.string() + ": " + s.message);
  check(world.pin(sheet, scene.pins), "pins");
  for (size_t b = 0; b < scene.boxes.size(); ++b) check(world.addBox(scene.boxes[b], nullptr), "boxes[" + std::to_string(b) + "]");
  for (size_t c = 0; c < scene.colliders.size(); ++c)
    check(world.addCollider(scene.colliders[c], nullptr), "colliders[" + std::to_string(c) + "]");
  for (size_t k = 0; k < scene.handles.size(); ++k) {
    HandleDesc h{sheet, scene.handles[k].particles, true, scene.handles[k].keys, scene.handles[k].release};
    check(world.addHandle(h, nullptr), "handles[" + std::to_string(k) + "]");
  }
  if (scene.foldLine && std::isnan(world.foldAngleDeg(sheet, *scene.foldLine)))
    throw SceneError(name + ": probe.fold_line: the line must have triangles on both sides");
  return sheet;
}

template <class T, size_t N>
static std::string nameOf(T value, const std::pair<const char*, T> (&named)[N]) {
  for (const auto& [n, v] : named)
    if (v == value) return n;
  return "unknown";
}
std::string globalSolveName(GlobalSolve g) { return nameOf(g, kGlobalSolves); }
std::string methodName(SolverMethod m) { return nameOf(m, kMethods); }

}  // namespace crease
