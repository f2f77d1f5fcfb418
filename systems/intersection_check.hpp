#pragma once
// Self-intersection diagnostic (DESIGN 1.5): counts pairs of non-adjacent triangles of a
// sheet that intersect. Broad phase: a uniform grid of triangle bounding boxes; narrow
// phase: each triangle's edges against the other triangle (Moeller-Trumbore), in double.
// Runs outside World::step: it feeds metrics only.
#include <array>
#include <cstdint>
#include <span>

#include "ecs/vec.hpp"

namespace crease {

int64_t countSelfIntersections(std::span<const Vec3f> positions, std::span<const std::array<uint32_t, 3>> triangles);

}  // namespace crease
