// The command line writes every metric DESIGN 3.2 names.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

using namespace crease;

TEST_CASE("command line: run writes metrics.json with every DESIGN 3.2 field", "[unit][cli]") {
  test::TempDir dir;
  const std::string scene = test::scenePath("hang.json").string();
  REQUIRE(test::runCli("run " + scene + " --quiet --png --out " + dir.path.string() +
                       " --set duration=0.1 --set solver.iterations=7") == 0);
  std::ifstream in(dir.path / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  for (const char* key : {"scene", "particles", "edges", "stencils", "colours", "threads", "steps", "substeps",
                          "iterations", "method", "ms_per_step", "finite", "max_edge_strain", "bending_energy",
                          "fold_angle_deg", "max_fold_angle_deg", "self_intersections", "max_self_intersections",
                          "max_drop_m", "state_hash"}) {
    INFO(key);
    CHECK(m.contains(key));
  }
  CHECK(m["iterations"] == 7);  // --set took effect
  CHECK(m["steps"] == 6);
  CHECK(m["particles"].is_number_integer());
  CHECK(m["colours"]["stretch"].is_number_integer());
  CHECK(m["finite"].is_boolean());
  CHECK(m["fold_angle_deg"].is_null());  // hang has no probe
  CHECK(m["state_hash"].is_string());
  CHECK(std::filesystem::file_size(dir.path / "final.png") > 1000);
}
