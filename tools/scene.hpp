#pragma once
// Scene files (DESIGN 3.3): strict JSON, validated field by field where they enter.
// Every error is a SceneError whose message names the file and the field or element.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "tools/scene_error.hpp"

namespace crease {

struct SceneHandle {
  std::vector<uint32_t> particles;  // sheet-local
  std::vector<Keyframe> keys;
  float release = std::numeric_limits<float>::infinity();
};

struct Scene {
  std::string name;
  std::filesystem::path file;
  double duration = 1.0;  // s
  float dt = 1.0f / 60.0f;  // s
  int64_t steps = 60;
  Vec3 gravity{0.0f, -9.81f, 0.0f};
  SheetDesc sheet;
  std::optional<GridDesc> grid;      // set when the sheet is generated
  std::filesystem::path meshFile;    // set when the sheet comes from an OBJ file
  std::vector<uint32_t> pins;        // sheet-local particles
  std::vector<SceneHandle> handles;
  std::vector<BoxDesc> boxes;
  std::vector<ColliderDesc> colliders;
  SolverSettings solver;
  std::optional<std::array<float, 4>> foldLine;  // probe line (x0, z0, x1, z1)
  std::vector<std::string> systems;  // as named in the file, for `crease info`
  std::vector<std::string> warnings;  // what the scene likely did not mean (printed, never fatal)
};

constexpr size_t kDefaultMaxParticles = 4'000'000;

// Reads a scene file, applies `--set key.path=value` overrides, and validates it.
Scene loadScene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {},
                size_t maxParticles = kDefaultMaxParticles);
// Same from text already in memory (`file` is only used in messages and for mesh paths).
Scene parseScene(const std::string& text, const std::filesystem::path& file,
                 const std::vector<std::string>& overrides = {}, size_t maxParticles = kDefaultMaxParticles);

// Populates an empty world with the scene; throws SceneError if the world refuses an element.
SheetId buildWorld(const Scene& scene, World& world);

std::string methodName(SolverMethod m);
std::string globalSolveName(GlobalSolve g);

}  // namespace crease
