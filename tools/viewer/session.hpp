#pragma once
// The viewer's world, without a window: a scene loaded into a World, stepped frame by frame
// with its metrics recorded, a particle grabbed by a handle and dragged, boxes dropped on the
// sheet, and the scripted input that tests replay. The window (main.cpp) draws it.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "crease/crease.hpp"
#include "tools/scene.hpp"
#include "tools/scene_runner.hpp"

namespace crease::view {

struct Ray {
  Vec3 origin, direction;  // direction of unit length
};

// One line of a --script file: at scene time `time` (s), a mouse event at window pixel
// (x, y), or a key.
struct ScriptEvent {
  enum Kind { kPress, kMove, kRelease, kKey } kind = kPress;
  double time = 0;
  double x = 0, y = 0;
  char key = 0;
};
// Lines "TIME press X Y", "TIME move X Y", "TIME release X Y", "TIME key K" ('#' starts a
// comment), in time order. Throws SceneError naming the file and line.
std::vector<ScriptEvent> loadScript(const std::filesystem::path& file);

class Session {
 public:
  // Loads a scene; on failure keeps the message (error()) and has no world.
  void load(const std::filesystem::path& file, const std::vector<std::string>& overrides);
  void reset() { load(file_, overrides_); }
  bool loaded() const { return world_ != nullptr; }
  const std::string& error() const { return error_; }              // the scene's or the step's
  const std::string& solverError() const { return solverError_; }  // the last refused setSolver
  const std::filesystem::path& file() const { return file_; }
  const std::vector<std::string>& overrides() const { return overrides_; }
  const Scene& scene() const { return scene_; }
  World& world() { return *world_; }
  const World& world() const { return *world_; }
  SheetId sheet() const { return sheet_; }

  // One step of the scene's dt; false (and error() set) once the world is non-finite.
  bool step();
  double lastStepMs() const { return lastStepMs_; }
  const StepRecord& lastStep() const { return lastStep_; }
  Metrics metrics() const { return recorder_->finish(*world_); }
  // Applies new solver settings; false (and error() set) if the world refuses them.
  bool setSolver(const SolverSettings& s);

  const std::vector<Vec3>& positions() const { return positions_; }
  std::array<Vec3, 2> bounds() const;  // the sheet's box now: lowest and highest x, y, z
  const std::vector<std::array<uint32_t, 3>>& triangles() const { return triangles_; }

  // Grabs the particle nearest where the ray first meets the sheet, holding it where it is;
  // false if the ray misses or that particle is pinned. drag moves it to where the ray meets the plane through its grab
  // point facing `normal` (the camera's view direction); release lets it go.
  bool grab(const Ray& ray, Vec3 normal);
  void drag(const Ray& ray);
  void release();
  bool grabbing() const { return handle_.has_value(); }
  uint32_t grabbedParticle() const { return grabbed_; }
  Vec3 grabPoint() const { return planePoint_; }  // where the grabbed particle was
  Vec3 dragTarget() const { return target_; }     // where the drag asks it to be
  // Drops a box onto the sheet's middle, pressing it down over half a second to the lowest
  // of the sheet under it plus room for two layers.
  void dropBox();

 private:
  void refreshPositions();
  void report(const Status& s) {  // a refused call shows in the panel, as a failed step does
    if (!s.ok()) error_ = s.message;
  }
  std::filesystem::path file_;
  std::vector<std::string> overrides_;
  std::string error_, solverError_;
  Scene scene_;
  std::unique_ptr<World> world_;
  SheetId sheet_;
  std::unique_ptr<MetricsRecorder> recorder_;
  StepRecord lastStep_;
  double lastStepMs_ = 0;
  std::vector<Vec3> positions_, rest_;
  std::vector<std::array<uint32_t, 3>> triangles_;
  uint64_t topology_ = UINT64_MAX;  // the sheet's topologyVersion that triangles_ and rest_ show
  std::optional<HandleId> handle_;
  uint32_t grabbed_ = 0;
  Vec3 planePoint_, planeNormal_, target_;
};

}  // namespace crease::view
