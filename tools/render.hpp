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

// Returns false if the file could not be written.
bool renderPng(const std::filesystem::path& file, const std::vector<Vec3>& positions,
               const std::vector<std::array<uint32_t, 3>>& triangles, const std::vector<RenderBox>& boxes,
               int width = 640, int height = 480);

}  // namespace crease
