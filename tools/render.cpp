#include "tools/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ecs/vec.hpp"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace crease {

Image renderImage(const std::vector<Vec3>& positions, const std::vector<std::array<uint32_t, 3>>& triangles,
                  const std::vector<RenderBox>& boxes, int width, int height) {
  // Camera: looking down at the x-z plane from the front right, y up on screen.
  const Vec3f eye = Vec3f(0.9f, 0.45f, 1.0f).normalized();
  const Vec3f right = Vec3f::UnitY().cross(eye).normalized();
  const Vec3f up = eye.cross(right);
  const Vec3f light = Vec3f(0.3f, 1.0f, 0.6f).normalized();
  std::vector<Vec3f> x(positions.size());
  for (size_t i = 0; i < x.size(); ++i) x[i] = {positions[i].x, positions[i].y, positions[i].z};

  // Frame the sheet with a margin; boxes are drawn where they fall.
  float u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
  for (const Vec3f& p : x) {
    u0 = std::min(u0, p.dot(right)), u1 = std::max(u1, p.dot(right));
    v0 = std::min(v0, p.dot(up)), v1 = std::max(v1, p.dot(up));
  }
  const float span = std::max({u1 - u0, (v1 - v0) * width / float(height), 1e-6f}) * 1.3f;
  const float cu = 0.5f * (u0 + u1), cv = 0.5f * (v0 + v1);
  const float scale = width / span;
  auto project = [&](const Vec3f& p) {
    return Vec3f((p.dot(right) - cu) * scale + 0.5f * width, 0.5f * height - (p.dot(up) - cv) * scale, p.dot(eye));
  };

  std::vector<uint8_t> rgb(size_t(width) * height * 3);
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const uint8_t shade = uint8_t(235 - 40 * j / height);
      uint8_t* px = &rgb[(size_t(j) * width + i) * 3];
      px[0] = shade, px[1] = shade, px[2] = uint8_t(std::min(255, shade + 10));
    }
  std::vector<float> depth(size_t(width) * height, -std::numeric_limits<float>::infinity());

  for (const auto& t : triangles) {
    const Vec3f a = x[t[0]], b = x[t[1]], c = x[t[2]];
    Vec3f n = (b - a).cross(c - a);
    if (n.squaredNorm() == 0 || !n.allFinite()) continue;
    n.normalize();
    const bool front = n.dot(eye) >= 0;  // the sheet's top side (+y at rest) faces the camera
    if (!front) n = -n;
    const float lambert = 0.35f + 0.65f * std::abs(n.dot(light));
    const Vec3f base = front ? Vec3f(250, 246, 232) : Vec3f(170, 196, 230);
    const Vec3f colour = base * lambert;
    const Vec3f pa = project(a), pb = project(b), pc = project(c);
    const int i0 = std::max(0, int(std::floor(std::min({pa.x(), pb.x(), pc.x()}))));
    const int i1 = std::min(width - 1, int(std::ceil(std::max({pa.x(), pb.x(), pc.x()}))));
    const int j0 = std::max(0, int(std::floor(std::min({pa.y(), pb.y(), pc.y()}))));
    const int j1 = std::min(height - 1, int(std::ceil(std::max({pa.y(), pb.y(), pc.y()}))));
    const float area = (pb.x() - pa.x()) * (pc.y() - pa.y()) - (pc.x() - pa.x()) * (pb.y() - pa.y());
    if (std::abs(area) < 1e-12f) continue;
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const float px = i + 0.5f, py = j + 0.5f;
        const float w0 = ((pb.x() - px) * (pc.y() - py) - (pc.x() - px) * (pb.y() - py)) / area;
        const float w1 = ((pc.x() - px) * (pa.y() - py) - (pa.x() - px) * (pc.y() - py)) / area;
        const float w2 = 1.0f - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = w0 * pa.z() + w1 * pb.z() + w2 * pc.z();
        float& d = depth[size_t(j) * width + i];
        if (z <= d) continue;
        d = z;
        uint8_t* out = &rgb[(size_t(j) * width + i) * 3];
        for (int k = 0; k < 3; ++k) out[k] = uint8_t(std::clamp(colour[k], 0.0f, 255.0f));
      }
  }

  // Box outlines, drawn over everything so a box pressing the sheet does not hide it; a box
  // far larger than the picture (a floor) would only cross it with lines, and is left out.
  for (const RenderBox& box : boxes) {
    const Vec3f extent(box.max.x - box.min.x, box.max.y - box.min.y, box.max.z - box.min.z);
    if (extent.maxCoeff() > 2.0f * span) continue;
    Vec3f corner[8];
    for (int k = 0; k < 8; ++k)
      corner[k] = {k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z};
    for (int k = 0; k < 8; ++k)
      for (int bit = 1; bit < 8; bit <<= 1) {
        if (k & bit) continue;
        const Vec3f p = project(corner[k]), q = project(corner[k | bit]);
        const int steps = int(std::min(4.0f * width, std::max(std::abs(q.x() - p.x()), std::abs(q.y() - p.y())))) + 1;
        for (int s = 0; s <= steps; ++s) {
          const float u = float(s) / float(steps);
          const int i = int(p.x() + u * (q.x() - p.x())), j = int(p.y() + u * (q.y() - p.y()));
          if (i < 0 || j < 0 || i >= width || j >= height) continue;
          uint8_t* out = &rgb[(size_t(j) * width + i) * 3];
          out[0] = 200, out[1] = 70, out[2] = 40;
        }
      }
  }
  return {width, height, std::move(rgb)};
}

bool writePng(const std::filesystem::path& file, const std::vector<Image>& panels) {
  if (panels.empty()) return false;
  const int height = panels[0].height;
  int width = 0;
  for (const Image& p : panels) width += p.width;
  std::vector<uint8_t> rgb(size_t(width) * height * 3);
  int x0 = 0;
  for (const Image& p : panels) {
    for (int j = 0; j < std::min(height, p.height); ++j)
      std::copy_n(&p.rgb[size_t(j) * p.width * 3], size_t(p.width) * 3, &rgb[(size_t(j) * width + x0) * 3]);
    x0 += p.width;
  }
  return stbi_write_png(file.string().c_str(), width, height, 3, rgb.data(), width * 3) != 0;
}

}  // namespace crease
