// The command line writes every metric DESIGN 3.2 names.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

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

TEST_CASE("command line: --png-every writes a numbered series and --png-at a strip", "[unit][cli]") {
  test::TempDir dir;
  REQUIRE(test::runCli("run " + test::scenePath("seed_fold.json").string() + " --quiet --out " + dir.path.string() +
                       " --set duration=0.5 --png-every 10 --png-at 0.1,0.4") == 0);
  CHECK(std::filesystem::file_size(dir.path / "frames" / "frame_00010.png") > 1000);
  CHECK(std::filesystem::exists(dir.path / "frames" / "frame_00030.png"));
  CHECK_FALSE(std::filesystem::exists(dir.path / "frames" / "frame_00031.png"));
  CHECK(std::filesystem::file_size(dir.path / "strip.png") > 1000);
  std::ifstream in(dir.path / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  for (const char* key : {"max_plastic_curvature", "max_damage", "plastic_stencils", "angular_momentum"}) {
    INFO(key);
    CHECK(m.contains(key));
  }
  CHECK(m["plastic_stencils"].is_number_integer());
}

TEST_CASE("command line: --trace writes a row per step that agrees with the metrics", "[unit][cli]") {
  // The L shape: at its 2 x 20 without Chebyshev acceleration the edge most strained at the
  // end is compressed, on the bottom edge below the arm's root (docs/stress.md, "Inner corners").
  test::TempDir dir;
  REQUIRE(test::runCli("run " + test::scenePath("stress/lshape.json").string() +
                       " --set solver.chebyshev_rho=0 --quiet --trace --out " + dir.path.string()) == 0);
  std::ifstream metricsFile(dir.path / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(metricsFile);
  const auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) out.push_back(cell);
    return out;
  };
  std::ifstream in(dir.path / "trace.csv");
  std::string line;
  REQUIRE(std::getline(in, line));
  const std::vector<std::string> header = cells(line);
  CHECK(header.front() == "step");
  CHECK(header.back() == "strain_cap_passes");
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const std::string& cell : cells(line)) row.push_back(std::stod(cell));
    REQUIRE(row.size() == header.size());
    rows.push_back(row);
  }
  REQUIRE(rows.size() == m["steps"].get<size_t>());
  double peak = 0, kinetic = 0, gain = -INFINITY, penetration = 0, capPasses = 0;
  for (size_t k = 0; k < rows.size(); ++k) {
    const std::vector<double>& r = rows[k];
    CHECK(r[0] == double(k + 1));
    CHECK(r[1] == Approx((k + 1) / 60.0).epsilon(1e-4));  // time_s
    CHECK(r[2] > 0);                                      // ms
    CHECK(r[3] == 2);                                     // substeps
    CHECK(std::abs(r[9]) == Approx(r[6]));                // the edge has the step's max strain
    CHECK(r[7] != r[8]);
    CHECK(r[11] == Approx(0.5));                          // the sheet's rest plane, y = 0.5 m
    CHECK(r[13] == 0);                                    // no triangle pair intersects
    peak = std::max(peak, r[6]);
    kinetic = std::max(kinetic, r[4]);
    gain = std::max(gain, r[5]);
    penetration = std::max(penetration, r[14]);
    capPasses += r[15];
  }
  CHECK(peak == Approx(m["peak_edge_strain"].get<double>()));
  CHECK(kinetic == Approx(m["max_kinetic_energy_j"].get<double>()));
  CHECK(std::max(gain, 0.0) == Approx(m["max_mechanical_energy_gain_j"].get<double>()).margin(1e-12));
  CHECK(penetration == Approx(m["max_penetration_m"].get<double>()).margin(1e-12));
  CHECK(capPasses == m["strain_cap_passes"].get<double>());
  const std::vector<double>& last = rows.back();
  CHECK(last[6] == Approx(m["max_edge_strain"].get<double>()));
  CHECK(last[9] < -0.05);                                 // compressed
  CHECK(last[12] < 1e-3);                                 // rest z: the bottom edge
  CHECK(last[10] > 0.05);                                 // rest x: below the arm's root at 0.1 m
  CHECK(last[10] < 0.12);
}
