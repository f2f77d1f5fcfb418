// The `crease` command line (DESIGN 3.2): run, info and validate a scene file.
// Exit codes: 0 success, 2 bad input (message on stderr), 3 simulation became non-finite.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "tools/scene.hpp"
#include "tools/scene_runner.hpp"

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitNonFinite = 3;

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Crease: thin-sheet folding with position-based dynamics"};
  app.require_subcommand(1);
  std::string sceneFile, outDir;
  std::vector<std::string> overrides;
  int threads = 1;
  size_t maxParticles = crease::kDefaultMaxParticles;
  bool obj = false, png = false, trace = false, quiet = false;
  int64_t pngEvery = 0;
  std::vector<double> pngAt;

  auto addSceneOptions = [&](CLI::App* c) {
    c->add_option("scene", sceneFile, "scene file (JSON)")->required();
    c->add_option("--set", overrides, "override a scene field: key.path=value (value parsed as JSON, else a string)");
    c->add_option("--max-particles", maxParticles, "refuse scenes with more particles than this")
        ->check(CLI::Range(size_t(1), size_t(1) << 40));
  };
  CLI::App* run = app.add_subcommand("run", "simulate a scene and write DIR/metrics.json");
  addSceneOptions(run);
  run->add_option("--out", outDir, "output directory (default out/<scene name>)");
  run->add_option("--threads", threads, "worker threads (0 = all hardware threads)")->check(CLI::Range(0, 4096));
  run->add_flag("--obj", obj, "write every step as DIR/frames/frame_NNNNN.obj");
  run->add_flag("--trace", trace, "write a row per step (energies, the most strained edge, ...) to DIR/trace.csv");
  run->add_flag("--png", png, "write a picture of the final state as DIR/final.png");
  run->add_option("--png-every", pngEvery, "also write a picture every N steps as DIR/frames/frame_NNNNN.png")
      ->check(CLI::Range(int64_t(1), int64_t(1) << 40));
  run->add_option("--png-at", pngAt, "times (s) to picture side by side in DIR/strip.png, e.g. --png-at 1,1.8,4")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 1e9));
  run->add_flag("--quiet", quiet, "no progress output");
  CLI::App* info = app.add_subcommand("info", "print mesh, constraint and colour counts and the systems switched on");
  addSceneOptions(info);
  CLI::App* validate = app.add_subcommand("validate", "check a scene and its mesh (exit 0, or 2 with a message)");
  addSceneOptions(validate);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }

  try {
    const crease::Scene scene = crease::loadScene(sceneFile, overrides, maxParticles);
    for (const std::string& w : scene.warnings) std::cerr << "crease: " << w << "\n";
    if (validate->parsed()) {
      crease::World world;
      crease::buildWorld(scene, world);
      std::cout << sceneFile << ": ok (" << world.info().particles << " particles)\n";
      return 0;
    }
    if (info->parsed()) {
      crease::World world;
      crease::buildWorld(scene, world);
      if (const crease::Status s = world.bake(); !s.ok()) throw crease::SceneError(sceneFile + ": " + s.message);
      const crease::WorldInfo i = world.info();
      std::cout << "scene      " << scene.name << "\n"
                << "particles  " << i.particles << "\n"
                << "triangles  " << scene.sheet.triangles.size() << "\n"
                << "edges      " << i.edges << " (stretch constraints)\n"
                << "stencils   " << i.stencils << " (bending constraints)\n"
                << "colours    stretch " << i.stretchColours << " + " << i.stretchOverflow << " serial"
                << (i.stretchLate ? " + " + std::to_string(i.stretchLate) + " late" : std::string())
                << " (lower bound " << i.stretchColourBound << "), bend " << i.bendColours << " + "
                << i.bendOverflow << " serial (lower bound " << i.bendColourBound << ")\n"
                << "pins       " << scene.pins.size() << "\n"
                << "handles    " << scene.handles.size() << "\n"
                << "boxes      " << scene.boxes.size() << "\n"
                << "colliders  " << scene.colliders.size() << "\n"
                << "systems    " << joined(scene.systems) << "\n"
                << "solver     " << crease::methodName(scene.solver.method) << ", global "
                << crease::globalSolveName(i.globalSolve) << ", dt " << scene.dt << " s, "
                << scene.solver.substeps << " substeps, " << scene.solver.iterations << " iterations, " << scene.steps
                << " steps\n";
      return 0;
    }
    crease::RunOptions options;
    options.threads = threads;
    options.out = outDir.empty() ? std::filesystem::path("out") / scene.name : std::filesystem::path(outDir);
    options.writeObj = obj;
    options.writeTrace = trace;
    options.writePng = png;
    options.pngEvery = pngEvery;
    for (double t : pngAt)
      if (!std::isfinite(t)) {
        std::cerr << "crease: --png-at: times must be finite numbers of seconds\n";
        return kExitBadInput;
      }
    options.pngAt = pngAt;
    std::sort(options.pngAt.begin(), options.pngAt.end());
    const bool showProgress = !quiet && isatty(STDERR_FILENO);
    if (showProgress)
      options.progress = [&](int64_t k, int64_t n) {
        if (k == n || k % std::max<int64_t>(1, n / 100) == 0)
          std::fprintf(stderr, "\r%s: step %lld/%lld", scene.name.c_str(), static_cast<long long>(k),
                       static_cast<long long>(n));
      };
    const crease::Metrics m = crease::runScene(scene, options);
    if (showProgress) std::fprintf(stderr, "\n");
    if (!m.finite) {
      std::cerr << "crease: " << sceneFile << ": the simulation became non-finite at " << m.error << "\n";
      return kExitNonFinite;
    }
    if (!quiet)
      std::cout << scene.name << ": " << m.steps << " steps, " << m.msPerStep << " ms/step, max edge strain "
                << m.maxEdgeStrain << "; wrote " << (*options.out / "metrics.json").string() << "\n";
    return 0;
  } catch (const crease::SceneError& e) {
    std::cerr << "crease: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::filesystem::filesystem_error& e) {
    std::cerr << "crease: " << e.what() << "\n";
    return kExitBadInput;
  }
}
