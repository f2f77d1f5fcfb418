// libFuzzer target: scene text -> parse -> build a world -> one step. A bad scene must end in
// a SceneError (or a non-ok Status), never a crash, a hang or another exception.
#include <cstddef>
#include <cstdint>
#include <string>

#include "crease/world.hpp"
#include "tools/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Small limits keep every input fast: at most 2,000 particles and 20 steps' worth of work.
    crease::Scene scene = crease::parseScene(text, "fuzz.json", {}, 2000);
    crease::World world;
    crease::buildWorld(scene, world);
    scene.solver.substeps = std::min(scene.solver.substeps, 4);
    scene.solver.iterations = std::min(scene.solver.iterations, 10);
    world.setSolver(scene.solver);
    world.step(scene.dt);
  } catch (const crease::SceneError&) {
  }
  return 0;
}
