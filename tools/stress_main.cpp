// crease_stress: runs the stress suite (tools/scenes/stress/suite.json) with each solver
// method and prints the README's table, or runs seeded random scenes. Exit 0 when the
// default method passes every row (and every random scene), 1 otherwise, 2 on bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "tools/stress.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Crease stress suite: scenes where position-based methods fail"};
  std::string suite = std::string(CREASE_SOURCE_DIR) + "/tools/scenes/stress/suite.json", table;
  std::vector<std::string> methods{"colored-gs"};
  int threads = 1, randomCount = 0;
  uint64_t seed = 1;
  app.add_option("--suite", suite, "the suite file");
  app.add_option("--methods", methods, "solver methods, one column each (the first is the one that must pass)")
      ->delimiter(',');
  app.add_option("--table", table, "write the markdown table here");
  app.add_option("--threads", threads, "worker threads")->check(CLI::Range(0, 4096));
  app.add_option("--random", randomCount, "run this many random scenes instead of the suite")->check(CLI::Range(0, 1 << 30));
  app.add_option("--seed", seed, "the first random scene's seed");
  CLI11_PARSE(app, argc, argv);

  crease::RunOptions options;
  options.threads = threads;
  try {
    bool allPass = true;
    if (randomCount > 0) {
      for (uint64_t s = seed; s < seed + uint64_t(randomCount); ++s) {
        const std::string text = crease::randomSceneJson(s);
        const crease::Scene scene = crease::parseScene(text, "random_" + std::to_string(s) + ".json");
        const auto failures = crease::stressFailures(scene, crease::runScene(scene, options), {0.5, 10.0});
        if (failures.empty()) continue;
        allPass = false;
        std::cout << "random scene, seed " << s << " (replay: crease_stress --random 1 --seed " << s << "):";
        for (const auto& f : failures) std::cout << " " << f << ";";
        std::cout << "\n" << text;
      }
      std::cout << randomCount << " random scenes from seed " << seed << (allPass ? ": all pass\n" : ": some failed\n");
      return allPass ? 0 : 1;
    }
    const auto rows = crease::loadStressSuite(suite);
    std::string md = "| scene |";
    for (const auto& m : methods) md += " " + m + " |";
    md += "\n|---|";
    for (size_t k = 0; k < methods.size(); ++k) md += "---|";
    md += "\n";
    for (const auto& row : rows) {
      md += "| " + row.name + " |";
      for (size_t k = 0; k < methods.size(); ++k) {
        std::vector<std::string> overrides = row.overrides;
        overrides.push_back("solver.method=" + methods[k]);
        const crease::Scene scene = crease::loadScene(row.scene, overrides);
        const crease::Metrics m = crease::runScene(scene, options);
        const auto failures = crease::stressFailures(scene, m, row.limits);
        std::string cell;
        for (const auto& f : failures) cell += (cell.empty() ? "" : "; ") + f;
        if (cell.empty()) cell = "pass";
        if (k == 0 && !failures.empty()) allPass = false;
        std::printf("%-40s %-11s %8.3f ms/step  %s\n", row.name.c_str(), methods[k].c_str(), m.msPerStep, cell.c_str());
        std::fflush(stdout);
        md += " " + cell + " |";
      }
      md += "\n";
    }
    if (!table.empty()) std::ofstream(table) << md;
    return allPass ? 0 : 1;
  } catch (const crease::SceneError& e) {
    std::cerr << "crease_stress: " << e.what() << "\n";
    return 2;
  }
}
