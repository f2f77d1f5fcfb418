#pragma once
// A small software rasteriser: an orthographic, z-buffered, two-sided shaded picture of
// a sheet (and the outline of the boxes), written as PNG through stb_image_write.
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "crease/types.hpp"

namespace crease {

struct RenderBox {
  Vec3 min, max;
};

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // row-major, 3 bytes a pixel
};

Image renderImage(const std::vector<Vec3>& positions, const std::vector<std::array<uint32_t, 3>>& triangles,
                  const std::vector<RenderBox>& boxes, int width = 640, int height = 480);
// Panels of equal height side by side. Returns false if the file could not be written.
bool writePng(const std::filesystem::path& file, const std::vector<Image>& panels);

inline bool renderPng(const std::filesystem::path& file, const std::vector<Vec3>& positions,
                      const std::vector<std::array<uint32_t, 3>>& triangles, const std::vector<RenderBox>& boxes) {
  return writePng(file, {renderImage(positions, triangles, boxes)});
}

}  // namespace crease
