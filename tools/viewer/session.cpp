#include "tools/viewer/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "tools/scene_error.hpp"

namespace crease::view {
namespace {

Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(float s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
float length(Vec3 a) { return std::sqrt(dot(a, a)); }

// The ray's parameter where it meets triangle (a, b, c), or infinity (Moeller-Trumbore).
float hitTriangle(const Ray& r, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e1 = b - a, e2 = c - a, p = cross(r.direction, e2);
  const float det = dot(e1, p);
  if (std::abs(det) < 1e-12f) return INFINITY;
  const Vec3 s = r.origin - a;
  const float u = dot(s, p) / det;
  const Vec3 q = cross(s, e1);
  const float v = dot(r.direction, q) / det;
  const float t = dot(e2, q) / det;
  return u >= 0 && v >= 0 && u + v <= 1 && t > 0 ? t : INFINITY;
}

}  // namespace

std::vector<ScriptEvent> loadScript(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw SceneError(file.string() + ": cannot read the script");
  std::vector<ScriptEvent> events;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    line = line.substr(0, line.find('#'));
    std::istringstream fields(line);
    std::string kind;
    ScriptEvent e;
    if (!(fields >> e.time)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      throw SceneError(file.string() + ":" + std::to_string(n) + ": expected a time (s) first");
    }
    fields >> kind;
    bool ok = std::isfinite(e.time) && e.time >= 0 && (events.empty() || e.time >= events.back().time);
    if (kind == "key") {
      e.kind = ScriptEvent::kKey;
      ok = ok && bool(fields >> e.key);
    } else {
      e.kind = kind == "press" ? ScriptEvent::kPress : kind == "move" ? ScriptEvent::kMove : ScriptEvent::kRelease;
      ok = ok && (kind == "press" || kind == "move" || kind == "release") && bool(fields >> e.x >> e.y) &&
           std::isfinite(e.x) && std::isfinite(e.y);
    }
    std::string rest;
    if (!ok || fields >> rest)
      throw SceneError(file.string() + ":" + std::to_string(n) +
                       ": expected \"TIME press|move|release X Y\" or \"TIME key K\", times in order");
    events.push_back(e);
  }
  return events;
}

void Session::load(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  file_ = file;
  overrides_ = overrides;
  error_.clear();
  solverError_.clear();
  world_.reset();
  recorder_.reset();
  handle_.reset();
  lastStep_ = {};
  lastStepMs_ = 0;
  try {
    scene_ = loadScene(file, overrides);
    auto world = std::make_unique<World>();
    sheet_ = buildWorld(scene_, *world);
    world_ = std::move(world);
  } catch (const std::exception& e) {  // SceneError, or what a bad file throws on the way
    error_ = e.what();
    return;
  }
  recorder_ = std::make_unique<MetricsRecorder>(scene_, *world_, sheet_);
  topology_ = UINT64_MAX;
  refreshPositions();
}

void Session::refreshPositions() {
  if (const uint64_t version = world_->topologyVersion(sheet_); version != topology_) {  // new, or refined
    topology_ = version;
    triangles_.resize(world_->triangleCount(sheet_));
    report(world_->copyTriangles(sheet_, triangles_));
    rest_.resize(world_->particleCount(sheet_));
    report(world_->copyRestPositions(sheet_, rest_));
  }
  positions_.resize(world_->particleCount(sheet_));
  report(world_->copyPositions(sheet_, positions_));
}

bool Session::step() {
  if (!world_ || !error_.empty()) return false;
  const auto t0 = std::chrono::steady_clock::now();
  const Status s = world_->step(scene_.dt);
  lastStepMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  lastStep_ = recorder_->record(*world_, lastStepMs_, s);
  if (!s.ok()) {
    error_ = "step " + std::to_string(world_->time()) + " s: " + s.message;
    return false;
  }
  refreshPositions();
  return true;
}

bool Session::setSolver(const SolverSettings& s) {
  if (!world_) return false;
  if (const Status status = world_->setSolver(s); !status.ok()) {
    solverError_ = "solver: " + status.message;
    return false;
  }
  scene_.solver = s;
  solverError_.clear();
  return true;
}

bool Session::grab(const Ray& ray, Vec3 normal) {
  if (!world_ || handle_) return false;
  float best = INFINITY;
  size_t hit = 0;
  for (size_t k = 0; k < triangles_.size(); ++k) {
    const auto& t = triangles_[k];
    const float s = hitTriangle(ray, positions_[t[0]], positions_[t[1]], positions_[t[2]]);
    if (s < best) best = s, hit = k;
  }
  if (!std::isfinite(best)) return false;
  const Vec3 point = ray.origin + best * ray.direction;
  grabbed_ = triangles_[hit][0];
  for (uint32_t i : triangles_[hit])
    if (length(positions_[i] - point) < length(positions_[grabbed_] - point)) grabbed_ = i;
  if (std::find(scene_.pins.begin(), scene_.pins.end(), grabbed_) != scene_.pins.end()) return false;
  HandleDesc h;
  h.sheet = sheet_;
  h.particles = {grabbed_};
  HandleId id;
  if (!world_->addHandle(h, &id).ok()) return false;  // a particle a scene handle drives
  handle_ = id;
  planePoint_ = target_ = positions_[grabbed_];
  planeNormal_ = normal;
  return true;
}

void Session::drag(const Ray& ray) {
  if (!handle_) return;
  const float along = dot(ray.direction, planeNormal_);
  if (std::abs(along) < 1e-6f) return;
  const float t = dot(planePoint_ - ray.origin, planeNormal_) / along;
  if (!(t > 0)) return;
  target_ = ray.origin + t * ray.direction;
  report(world_->setHandleTarget(*handle_, target_ - planePoint_, scene_.dt));
}

void Session::release() {
  if (!handle_) return;
  report(world_->removeHandle(*handle_));
  handle_.reset();
}

std::array<Vec3, 2> Session::bounds() const {
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& p : positions_) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  return {lo, hi};
}

void Session::dropBox() {
  if (!world_) return;
  const auto [lo, hi] = bounds();
  // A box over the sheet's middle, a third of its width, pressing down to the lowest of the
  // sheet under it plus room for two layers at the collision thickness.
  const float half = std::max(hi.x - lo.x, hi.z - lo.z) / 6, height = 0.5f * half;
  const Vec3 centre = 0.5f * (lo + hi);
  float floor = INFINITY, edges = 0;
  for (const Vec3& p : positions_)
    if (std::abs(p.x - centre.x) <= half && std::abs(p.z - centre.z) <= half) floor = std::min(floor, p.y);
  for (const auto& t : triangles_) edges += length(rest_[t[0]] - rest_[t[1]]);
  const Material& m = scene_.sheet.material;
  const float collision = m.collisionThickness > 0 ? m.collisionThickness : 0.25f * edges / float(std::max<size_t>(1, triangles_.size()));
  if (!std::isfinite(floor)) floor = lo.y;
  BoxDesc box;
  box.min = {centre.x - half, hi.y + 0.02f, centre.z - half};
  box.max = {centre.x + half, hi.y + 0.02f + height, centre.z + half};
  BoxId id;
  if (!world_->addBox(box, &id).ok()) return;
  report(world_->setBoxTarget(id, {0, floor + m.thickness + 2 * collision - box.min.y, 0}, 0.5f));
}

}  // namespace crease::view
