// crease_stress: runs the stress suite (tools/scenes/stress/suite.json) with each solver
// method and prints the README's table, or runs seeded random scenes. Exit 0 when the first
// method passes every row (a row with a known failure must survive, and must not pass: then
// its note is stale) and every random scene survives; 1 otherwise; 2 on bad input.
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
  bool nocap = false, nochebyshev = false;
  app.add_option("--suite", suite, "the suite file");
  app.add_option("--methods", methods,
                 "solver methods, one column each (the first is the one that must pass); METHOD+nocap turns the "
                 "strain cap off, METHOD+nochebyshev turns Chebyshev acceleration off")
      ->delimiter(',');
  app.add_option("--table", table, "write the markdown table here");
  app.add_option("--threads", threads, "worker threads")->check(CLI::Range(0, 4096));
  app.add_option("--random", randomCount, "run this many random scenes instead of the suite")->check(CLI::Range(0, 1 << 30));
  app.add_option("--seed", seed, "the first random scene's seed");
  app.add_flag("--nocap", nocap, "random scenes with the strain cap off");
  app.add_flag("--nochebyshev", nochebyshev, "random scenes without Chebyshev acceleration");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints the help, or the error and a usage hint
    return code == 0 ? 0 : 2;      // bad input, as for the crease command line
  }

  crease::RunOptions options;
  options.threads = threads;
  try {
    bool ok = true;
    if (randomCount > 0) {
      for (uint64_t s = seed; s < seed + uint64_t(randomCount); ++s) {
        const std::string text = crease::randomSceneJson(s, !nocap, !nochebyshev);
        const auto outcome = crease::runStress(crease::parseScene(text, "random_" + std::to_string(s) + ".json"),
                                               crease::kSurvivalLimits, options);
        if (outcome.survival.empty()) continue;
        ok = false;
        std::cout << "random scene, seed " << s << " (replay: crease_stress --random 1 --seed " << s
                  << (nocap ? " --nocap" : "") << (nochebyshev ? " --nochebyshev" : "") << "): " << crease::joinFailures(outcome.survival) << "\n"
                  << text << "\n";
      }
      std::cout << randomCount << " random scenes from seed " << seed << (ok ? ": all survive\n" : ": some failed\n");
      return ok ? 0 : 1;
    }
    const auto rows = crease::loadStressSuite(suite);
    const auto cannotWriteTable = [&] {
      std::cerr << "crease_stress: cannot write the table to " << table << "\n";
      return 2;
    };
    // A bad path fails before the rows run; opened to append, an old table outlives a run
    // that stops on bad input.
    if (!table.empty() && !std::ofstream(table, std::ios::app)) return cannotWriteTable();
    std::string md = "| scene |";
    for (const auto& m : methods) md += " " + m + " |";
    md += "\n|---|";
    for (size_t k = 0; k < methods.size(); ++k) md += "---|";
    md += "\n";
    for (const auto& row : rows) {
      md += "| " + row.name + " |";
      for (size_t k = 0; k < methods.size(); ++k) {
        const auto outcome = crease::runStress(row.scene, row.overrides, methods[k], row.limits, options);
        char peak[80];
        std::snprintf(peak, sizeof peak, " (peak strain %.2g)", outcome.metrics.peakEdgeStrain);
        std::string cell = outcome.failures.empty() ? std::string("pass") + peak : crease::joinFailures(outcome.failures);
        if (!outcome.failures.empty() && outcome.survival.empty()) cell += " (survives)";
        if (k == 0) {
          if (!outcome.survival.empty()) ok = false;
          if (row.knownFailure.empty() && !outcome.failures.empty()) ok = false;
          if (!row.knownFailure.empty() && outcome.failures.empty()) {
            ok = false;
            std::cout << row.name << ": passes now; remove its known_failure\n";
          }
        }
        std::printf("%-44s %-11s %8.3f ms/step  %s\n", row.name.c_str(), methods[k].c_str(), outcome.metrics.msPerStep,
                    cell.c_str());
        std::fflush(stdout);
        md += " " + cell + " |";
      }
      md += "\n";
    }
    if (!table.empty() && !(std::ofstream(table) << md).flush()) return cannotWriteTable();
    return ok ? 0 : 1;
  } catch (const crease::SceneError& e) {
    std::cerr << "crease_stress: " << e.what() << "\n";
    return 2;
  }
}
