#pragma once
// The viewer's orbit camera: a target, a distance, yaw and pitch; perspective, y up. Gives
// OpenGL's column-major matrices and the ray through a window pixel.
#include <algorithm>
#include <array>
#include <cmath>

#include "tools/viewer/session.hpp"

namespace crease::view {

struct Camera {
  Vec3 target;
  float distance = 1, yaw = 0.6f, pitch = 0.45f;  // m, rad, rad
  float fovY = 0.7f;                               // rad
  float shiftX = 0.25f;  // the view's centre, right of the window's (NDC): the panel sits left

  Vec3 eye() const {
    return {target.x + distance * std::cos(pitch) * std::sin(yaw), target.y + distance * std::sin(pitch),
            target.z + distance * std::cos(pitch) * std::cos(yaw)};
  }
  // The unit vectors of the view: right, up and forward (towards the target).
  std::array<Vec3, 3> basis() const {
    const Vec3 e = eye();
    Vec3 f{target.x - e.x, target.y - e.y, target.z - e.z};
    const float fl = std::sqrt(f.x * f.x + f.y * f.y + f.z * f.z);
    f = {f.x / fl, f.y / fl, f.z / fl};
    Vec3 r{-f.z, 0, f.x};  // forward x (0, 1, 0)
    const float rl = std::max(1e-6f, std::sqrt(r.x * r.x + r.z * r.z));
    r = {r.x / rl, 0, r.z / rl};
    const Vec3 u{r.y * f.z - r.z * f.y, r.z * f.x - r.x * f.z, r.x * f.y - r.y * f.x};
    return {r, u, f};
  }
  std::array<float, 16> view() const {
    const auto [r, u, f] = basis();
    const Vec3 e = eye();
    const auto d = [&](Vec3 a) { return a.x * e.x + a.y * e.y + a.z * e.z; };
    return {r.x, u.x, -f.x, 0, r.y, u.y, -f.y, 0, r.z, u.z, -f.z, 0, -d(r), -d(u), d(f), 1};
  }
  std::array<float, 16> projection(float aspect) const {
    const float n = 0.01f * distance, fa = 100.0f * distance, c = 1.0f / std::tan(0.5f * fovY);
    return {c / aspect, 0, 0, 0, 0, c, 0, 0, -shiftX, 0, (fa + n) / (n - fa), -1, 0, 0, 2 * fa * n / (n - fa), 0};
  }
  // The ray from the eye through pixel (x, y) of a width x height window (y down).
  Ray ray(double x, double y, int width, int height) const {
    const auto [r, u, f] = basis();
    const float t = std::tan(0.5f * fovY), aspect = float(width) / float(std::max(1, height));
    const float sx = (float(2 * x / width - 1) - shiftX) * t * aspect, sy = float(1 - 2 * y / height) * t;
    Vec3 d{f.x + sx * r.x + sy * u.x, f.y + sx * r.y + sy * u.y, f.z + sx * r.z + sy * u.z};
    const float l = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    return {eye(), {d.x / l, d.y / l, d.z / l}};
  }
};

}  // namespace crease::view
