// Bad input gets a clear error naming the file and the field or element, and exit 2.
#include <catch2/catch.hpp>
#include <filesystem>

#include "engine/src/world_state.hpp"
#include "test_support.hpp"

using namespace crease;
using Catch::Matchers::Contains;

namespace {

const char* kGood = R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]}}})";

// The SceneError message for a scene text (with extra files beside it), or "" if accepted.
std::string errorOf(const std::string& text, const std::vector<std::pair<std::string, std::string>>& files = {},
                    const std::vector<std::string>& overrides = {}, size_t maxParticles = kDefaultMaxParticles) {
  test::TempDir dir;
  for (const auto& [name, body] : files) dir.write(name, body);
  const auto file = dir.write("scene.json", text);
  try {
    const Scene scene = loadScene(file, overrides, maxParticles);
    World world;
    buildWorld(scene, world);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

std::string meshScene(const std::string& obj) {
  return errorOf(R"({"sheet": {"mesh": "sheet.obj"}})", {{"sheet.obj", obj}});
}

const char* kSquare = "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\n";

}  // namespace

TEST_CASE("bad input: a good scene is accepted", "[unit][input]") { CHECK(errorOf(kGood) == ""); }

TEST_CASE("bad input: files that are missing, empty or not JSON", "[unit][input]") {
  try {
    loadScene("/nonexistent/scene.json");
    FAIL("accepted a missing file");
  } catch (const SceneError& e) {
    CHECK_THAT(e.what(), Contains("/nonexistent/scene.json") && Contains("no such scene file"));
  }
  CHECK_THAT(errorOf(""), Contains("scene.json") && Contains("empty"));
  CHECK_THAT(errorOf("{\n  \"sheet\": {\n    \"grid\": ,\n  }\n}"), Contains("malformed JSON") && Contains("line 3, column 13"));
  CHECK_THAT(errorOf("[1, 2]"), Contains("scene: must be an object"));
}

TEST_CASE("bad input: unknown fields and wrong types name the field", "[unit][input]") {
  CHECK_THAT(errorOf(R"({"sheet": {"grid": {"size": [0.1, 0.1], "colour": 3}}})"),
             Contains("sheet.grid.colour") && Contains("unknown field"));
  CHECK_THAT(errorOf(R"({"sheets": {}})"), Contains("sheets: unknown field"));
  CHECK_THAT(errorOf(R"({"duration": "long", "sheet": {"grid": {}}})"), Contains("duration: must be a number"));
  CHECK_THAT(errorOf(R"({"sheet": {"grid": {"resolution": [5.5, 5]}}})"),
             Contains("sheet.grid.resolution[0]: must be an integer"));
  CHECK_THAT(errorOf(R"({"sheet": {"grid": {"size": [0.1]}}})"), Contains("sheet.grid.size: must have 2 elements"));
  CHECK_THAT(errorOf(R"({"sheet": {"grid": {"dome": "2 mm"}}})"), Contains("sheet.grid.dome: must be a number"));
  CHECK_THAT(errorOf(R"({"gravity": [0, true, 0], "sheet": {"grid": {}}})"), Contains("gravity[1]: must be a number"));
  CHECK_THAT(errorOf(R"({"duration": 1})"), Contains("needs a sheet"));
}

TEST_CASE("bad input: numbers out of range", "[unit][input]") {
  CHECK_THAT(errorOf(kGood, {}, {"sheet.material.density=-1"}), Contains("sheet.material.density: must be positive"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.material.bending_stiffness=-3e-4"}),
             Contains("sheet.material.bending_stiffness: must be non-negative"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.dt=0"}), Contains("solver.dt: must be positive"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.iterations=0"}), Contains("solver.iterations: must be between 1"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.substeps=2.5"}), Contains("solver.substeps: must be an integer"));
  CHECK_THAT(errorOf(R"({"duration": 1e999, "sheet": {"grid": {}}})"), Contains("scene.json: malformed JSON") && Contains("1e999"));
  CHECK_THAT(errorOf(kGood, {}, {"duration=1e39"}), Contains("duration: must be finite"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.damping=-0.1"}), Contains("solver.damping: must be non-negative"));
  // Adaptive substeps are gone: their keys are refused like any unknown key.
  CHECK_THAT(errorOf(kGood, {}, {"solver.max_substep_factor=4"}), Contains("max_substep_factor"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.strain_cap=-0.1"}), Contains("solver.strain_cap: must be non-negative"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.strain_cap=1"}), Contains("solver.strain_cap: must be below 1"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.chebyshev_rho=-0.5"}), Contains("solver.chebyshev_rho: must be non-negative"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.chebyshev_rho=1"}), Contains("solver.chebyshev_rho: must be below 1"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.grid.resolution=[1,5]"}), Contains("sheet.grid.resolution[0]"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.material.collision_thickness=-1e-3"}),
             Contains("sheet.material.collision_thickness: must be non-negative"));
}

TEST_CASE("bad input: sheet.refine names the field, and the API refuses the same", "[unit][input][refine]") {
  CHECK(errorOf(kGood, {}, {R"(sheet.refine={"enabled":true,"max_particles":100,"min_edge":0.01,"max_splits_per_step":4})"}) == "");
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.depth=2"}), Contains("sheet.refine.depth: unknown field"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.max_particles=24"}),
             Contains("sheet.refine.max_particles: must be at least the sheet's own 25 particles"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.min_edge=0"}), Contains("sheet.refine.min_edge: must be positive"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.min_edge=-1"}), Contains("sheet.refine.min_edge: must be positive"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.max_splits_per_step=0"}), Contains("sheet.refine.max_splits_per_step"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.enabled=1"}), Contains("sheet.refine.enabled: must be true or false"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.refine.enabled=true", "sheet.material.stretch_compliance=1e-3"}),
             Contains("sheet.refine: needs an inextensible sheet"));
  World world;
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 5));
  desc.refine.enabled = true;
  desc.refine.maxParticles = 24;
  CHECK_THAT(world.addSheet(desc, nullptr).message, Contains("refine max_particles"));
  desc.refine.maxParticles = 0, desc.refine.minEdge = -1;
  CHECK_THAT(world.addSheet(desc, nullptr).message, Contains("refine min_edge"));
  desc.refine.minEdge = 1e-4f;  // the mean edge is 2.9 cm
  CHECK_THAT(world.addSheet(desc, nullptr).message, Contains("refine min_edge") && Contains("a tenth of the mean edge"));
  desc.refine.minEdge = 0, desc.refine.maxSplitsPerStep = 0;
  CHECK_THAT(world.addSheet(desc, nullptr).message, Contains("refine max_splits_per_step"));
  CHECK(world.info().particles == 0);  // nothing was added
}

TEST_CASE("scene: collision_thickness 0 asks for the default, as Material's 0 does", "[unit][input]") {
  const char* text = R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]},
                                   "systems": ["stretch", "bend", "self_collision"]}})";
  test::TempDir dir;
  const auto file = dir.write("scene.json", text);
  const Scene zero = loadScene(file, {"sheet.material.collision_thickness=0"});
  CHECK(zero.sheet.material.collisionThickness == 0.0f);
  World world;
  buildWorld(zero, world);
  const SheetRecord& sheet = stateOf(world).sheets[0];
  CHECK(sheet.material.collisionThickness > 0.0f);
  CHECK(sheet.material.collisionThickness == 0.25f * sheet.meanEdgeLength);  // the world's default
  CHECK(loadScene(file, {"sheet.material.collision_thickness=0.01"}).sheet.material.collisionThickness == 0.01f);
}

TEST_CASE("bad input: pins, boxes, methods and systems", "[unit][input]") {
  CHECK_THAT(errorOf(kGood, {}, {"pins=[{\"particles\": [0, 25]}]"}), Contains("pins[0].particles[1]") && Contains("between 0 and 24"));
  CHECK_THAT(errorOf(kGood, {}, {"pins=[{\"corner\": \"middle\"}]"}), Contains("pins[0].corner: unknown corner"));
  CHECK_THAT(errorOf(kGood, {}, {"pins=[{\"region\": {\"min\": [5,5,5], \"max\": [6,6,6]}}]"}),
             Contains("pins[0].region: selects no particle"));
  CHECK_THAT(errorOf(kGood, {}, {"boxes=[{\"min\": [0,1,0], \"max\": [1,0,1]}]"}), Contains("boxes[0]: min exceeds max"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.method=gauss"}), Contains("solver.method: unknown method 'gauss'"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.systems=[\"stretch\",\"glue\"]"}), Contains("sheet.systems[1]: unknown system 'glue'"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.systems=[\"stretch\",\"self_collision_edges\"]"}),
             Contains("sheet.systems: self_collision_edges needs self_collision"));
  CHECK_THAT(errorOf(kGood, {}, {"handles=[{\"corner\": \"top-left\", \"keys\": [{\"t\": 1, \"offset\": [0,0,0]}, {\"t\": 0, \"offset\": [0,0,0]}]}]"}),
             Contains("handles[0].keys[1].t: keys must be in time order"));
  CHECK_THAT(errorOf(kGood, {}, {"probe.fold_line=[[5,0],[5,1]]"}), Contains("probe.fold_line"));
  CHECK_THAT(errorOf(kGood, {}, {"pins=[{\"first_rows\": 6}]"}), Contains("pins[0].first_rows") && Contains("between 1 and 5"));
  CHECK_THAT(errorOf(kGood, {}, {"pins=[{\"first_rows\": 1, \"first_columns\": 1}]"}), Contains("needs exactly one of"));
}

TEST_CASE("scene: first_rows pins whole rows of a grid, first_columns the start of every row", "[unit][input]") {
  test::TempDir dir;
  const auto file = dir.write("scene.json", kGood);  // 5 x 5
  CHECK(loadScene(file, {"pins=[{\"first_rows\": 2}]"}).pins == std::vector<uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
  CHECK(loadScene(file, {"pins=[{\"first_columns\": 2}]"}).pins ==
        std::vector<uint32_t>{0, 1, 5, 6, 10, 11, 15, 16, 20, 21});
}

TEST_CASE("bad input: a scene over the particle limit is refused before anything is allocated", "[unit][input]") {
  // 100000 x 100000 particles would need hundreds of GB: refused from the count alone.
  CHECK_THAT(errorOf(kGood, {}, {"sheet.grid.resolution=[100000,100000]"}),
             Contains("sheet.grid") && Contains("more than the limit of 4000000"));
  CHECK_THAT(errorOf(kGood, {}, {}, 10), Contains("more than the limit of 10"));
  std::string obj;
  for (int i = 0; i < 20; ++i) obj += "v 0 0 0\n";
  CHECK_THAT(errorOf(R"({"sheet": {"mesh": "sheet.obj"}})", {{"sheet.obj", obj}}, {}, 10),
             Contains("sheet.obj") && Contains("particle limit of 10"));
}

TEST_CASE("bad input: meshes that are not clean triangle meshes", "[unit][input][mesh]") {
  CHECK_THAT(errorOf(R"({"sheet": {"mesh": "missing.obj"}})"), Contains("missing.obj: cannot open"));
  // A device never ends: refused rather than read forever (found while writing the fuzz targets).
  CHECK_THAT(errorOf(R"({"sheet": {"mesh": "/dev/zero"}})"), Contains("/dev/zero: is not a regular file"));
  CHECK_THAT(meshScene(std::string(kSquare) + "f 1 2 3 4\n"), Contains("sheet.obj:5") && Contains("must be made of triangles"));
  CHECK_THAT(meshScene(kSquare), Contains("sheet.obj: the mesh has no faces"));
  CHECK_THAT(meshScene(""), Contains("sheet.obj: the mesh has no vertices"));
  CHECK_THAT(meshScene(std::string(kSquare) + "f 1 2 9\n"), Contains("sheet.obj:5") && Contains("face index '9' is out of range"));
  CHECK_THAT(meshScene(std::string(kSquare) + "f 1 3 2\nf 1 4 3\nf 2 1 3\n"), Contains("sheet.obj") && Contains("duplicates triangle 0"));
  CHECK_THAT(meshScene(std::string(kSquare) + "v 0.5 1 0.5\nv 0.5 -1 0.5\nf 1 3 2\nf 1 5 3\nf 3 1 6\n"),
             Contains("sheet.obj") && Contains("non-manifold"));
  CHECK_THAT(meshScene("v 0 0 0\nv 1 0 0\nv 2 0 1e-12\nf 1 2 3\n"), Contains("sheet.obj") && Contains("triangle 0 is degenerate"));
  CHECK_THAT(meshScene("v 0 0 0\nv 1 0 nan\nv 0 0 1\nf 1 2 3\n"), Contains("sheet.obj:2") && Contains("non-finite"));
  CHECK_THAT(meshScene("v 0 0 0\nv 1 0 1e39\nv 0 0 1\nf 1 2 3\n"), Contains("sheet.obj:2") && Contains("non-finite"));
  CHECK_THAT(meshScene(std::string(kSquare) + "f 1 3 2\nf 1 3 4\n"), Contains("wound inconsistently"));
  CHECK_THAT(meshScene(std::string(kSquare) + "f 1 3 2\n"), Contains("vertex 3 is used by no triangle"));
  CHECK(meshScene(std::string(kSquare) + "f 1 3 2\nf 1 4 3\n") == "");
}

TEST_CASE("bad input: a scene whose file name gives no usable name is refused, not aborted", "[unit][input]") {
  test::TempDir dir;
  const auto file = dir.write("..json", kGood);  // stem "."
  try {
    loadScene(file);
    FAIL("accepted");
  } catch (const SceneError& e) {
    CHECK_THAT(e.what(), Contains("name: must be a non-empty name"));
  }
}

TEST_CASE("bad input: --set needs key=value and addresses existing structure", "[unit][input]") {
  CHECK_THAT(errorOf(kGood, {}, {"solver.iterations"}), Contains("must be key.path=value"));
  CHECK_THAT(errorOf(kGood, {}, {"sheet.grid.size.x=1"}), Contains("no such array element"));
  CHECK(errorOf(kGood, {}, {"solver.iterations=7", "name=other"}) == "");
}

TEST_CASE("command line: bad input exits 2 with a message and writes no metrics", "[unit][input][cli]") {
  test::TempDir dir;
  const auto bad = dir.write("bad.json", R"({"sheet": {"grid": {"size": [0.1, -0.1]}}})");
  std::string err;
  CHECK(test::runCli("validate " + bad.string(), &err) == 2);
  CHECK_THAT(err, Contains("bad.json") && Contains("sheet.grid.size[1]: must be positive"));
  const auto out = dir.path / "out";
  CHECK(test::runCli("run " + bad.string() + " --quiet --out " + out.string(), &err) == 2);
  CHECK_FALSE(std::filesystem::exists(out / "metrics.json"));
  CHECK(test::runCli("validate " + (dir.path / "nope.json").string(), &err) == 2);
  CHECK_THAT(err, Contains("nope.json"));
  CHECK(test::runCli("run", &err) == 2);  // no scene given
  const auto good = dir.write("good.json", kGood);
  CHECK(test::runCli("validate " + good.string()) == 0);
}

TEST_CASE("bad input: mass scales name the entry and the particle", "[unit][input]") {
  const std::string head = R"({"sheet": {"grid": {"size": [0.1, 0.1], "resolution": [5, 5]}}, "mass_scale": )";
  CHECK(errorOf(head + R"([{"corner": "top-left", "factor": 1000}]})") == "");
  CHECK_THAT(errorOf(head + R"([{"corner": "top-left", "factor": 0}]})"), Contains("mass_scale[0].factor"));
  CHECK_THAT(errorOf(head + R"([{"corner": "top-left", "factor": -2}]})"), Contains("mass_scale[0].factor"));
  CHECK_THAT(errorOf(head + R"([{"corner": "top-left", "factor": 1e9}]})"), Contains("mass_scale[0].factor"));
  CHECK_THAT(errorOf(head + R"([{"corner": "top-left"}]})"), Contains("mass_scale[0]") && Contains("factor"));
  CHECK_THAT(errorOf(head + R"([{"particles": [99], "factor": 2}]})"), Contains("mass_scale[0].particles[0]"));
  // Factors multiply: past float range, the world names the particle.
  std::string many = "[";
  for (int k = 0; k < 8; ++k) many += std::string(k ? "," : "") + R"({"corner": "top-left", "factor": 1e6})";
  CHECK_THAT(errorOf(head + many + "]}"), Contains("mass scale of particle 20"));
  World world;
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 3, {0, 0, 0}), kSystemStretch);
  desc.massScale = {1, 1, 1};
  SheetId id;
  CHECK_THAT(world.addSheet(desc, &id).message, Contains("3 factors for 9 particles"));
}

TEST_CASE("bad input: solver.global names what it knows, and refuses plain PBD", "[unit][input][global]") {
  CHECK_THAT(errorOf(kGood, {}, {"solver.global=\"multigrid\""}),
             Contains("solver.global: unknown global solve 'multigrid' (known: direct, off)"));
  CHECK_THAT(errorOf(kGood, {}, {"solver.global=\"direct\"", "solver.method=\"pbd\""}),
             Contains("solver.global: must be \"off\" with method pbd"));
  CHECK(errorOf(kGood, {}, {"solver.global=\"off\"", "solver.method=\"pbd\""}) == "");
  CHECK_THAT(errorOf(kGood, {}, {"solver.global_stiffness=0"}), Contains("solver.global_stiffness: must be positive"));
  World world;
  SolverSettings s;
  s.global = GlobalSolve::kDirect;
  s.method = SolverMethod::kPbd;
  const Status refused = world.setSolver(s);
  CHECK(!refused.ok());
  CHECK_THAT(refused.message, Contains("solver global must be off with method pbd"));
  std::string err;
  test::TempDir dir;
  const auto file = dir.write("scene.json", kGood);
  CHECK(test::runCli("run " + file.string() + " --set solver.global=sparse --out " + dir.path.string(), &err) == 2);
  CHECK_THAT(err, Contains("solver.global: unknown global solve 'sparse'"));
}
