#pragma once
// Helpers shared by the tests: scene files of the tree, temporary files, running the CLI.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "crease/grid.hpp"
#include "tools/scene.hpp"
#include "tools/scene_runner.hpp"

namespace crease::test {

// A generated sheet ready for World::addSheet.
inline SheetDesc gridSheet(const GridDesc& grid, uint32_t systems = kSystemStretch | kSystemBend) {
  GridMesh mesh;
  REQUIRE(makeGrid(grid, &mesh).ok());
  SheetDesc s;
  s.positions = std::move(mesh.positions);
  s.triangles = std::move(mesh.triangles);
  s.systems = systems;
  return s;
}

// Keeps the triangles whose centre (x, z) `keep` accepts, and only the particles they use.
template <class Keep>
void cutSheet(SheetDesc& desc, Keep&& keep) {
  std::vector<std::array<uint32_t, 3>> kept;
  for (const auto& t : desc.triangles) {
    const auto& p = desc.positions;
    if (keep((p[t[0]].x + p[t[1]].x + p[t[2]].x) / 3, (p[t[0]].z + p[t[1]].z + p[t[2]].z) / 3)) kept.push_back(t);
  }
  std::vector<int> index(desc.positions.size(), -1);
  std::vector<Vec3> used;
  for (auto& t : kept)
    for (uint32_t& v : t) {
      if (index[v] < 0) index[v] = int(used.size()), used.push_back(desc.positions[v]);
      v = uint32_t(index[v]);
    }
  desc.positions = std::move(used);
  desc.triangles = std::move(kept);
}

// A square grid of n x n particles, `size` metres wide, its (x min, z min) corner at origin.
inline GridDesc squareGrid(float size, int n, Vec3 origin = {}) {
  GridDesc g;
  g.sizeX = g.sizeZ = size, g.resolutionX = g.resolutionZ = n, g.origin = origin;
  return g;
}

inline std::filesystem::path sourceDir() { return CREASE_SOURCE_DIR; }
inline std::filesystem::path scenePath(const std::string& name) { return sourceDir() / "tools" / "scenes" / name; }

// A fresh temporary directory per call, removed by the destructor.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    static int counter = 0;
    path = std::filesystem::temp_directory_path() /
           ("crease_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const auto file = path / name;
    std::ofstream(file, std::ios::binary) << text;
    return file;
  }
};

// Runs a program (by default the crease binary); returns its exit code, with stderr captured
// into *err.
inline int runCli(const std::string& args, std::string* err = nullptr, const char* program = CREASE_BIN) {
  TempDir tmp;
  const auto errFile = tmp.path / "stderr.txt";
  const std::string cmd = std::string(program) + " " + args + " >/dev/null 2>" + errFile.string();
  const int status = std::system(cmd.c_str());
  if (err) {
    std::ifstream in(errFile);
    err->assign(std::istreambuf_iterator<char>(in), {});
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Builds the scene's world and runs it to the end; returns its sheet.
inline SheetId runToEnd(const Scene& scene, World& world) {
  const SheetId id = buildWorld(scene, world);
  for (int64_t k = 0; k < scene.steps; ++k) REQUIRE(world.step(scene.dt).ok());
  return id;
}

inline Metrics runSceneFile(const std::string& name, const std::vector<std::string>& overrides = {}, int threads = 1) {
  const Scene scene = loadScene(scenePath(name), overrides);
  RunOptions options;
  options.threads = threads;
  return runScene(scene, options);
}

}  // namespace crease::test
