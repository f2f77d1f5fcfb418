#pragma once
// Edges and bending stencils of a triangle mesh, with the validation that keeps bad
// meshes out of the solver (DESIGN 2: input is validated where it enters).
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "crease/types.hpp"

namespace crease {

struct SheetTopology {
  std::vector<std::array<uint32_t, 2>> edges;     // local indices (lo, hi), sorted
  std::vector<float> edgeArea;                    // each edge's share of sheet area, m^2
  std::vector<std::array<uint32_t, 4>> stencils;  // (x0, x1, x2, x3) as in StencilStore, in edge order
  std::vector<float> vertexArea;                  // a third of the adjacent triangles' area, m^2
};

// Rejects (with a message naming the element): no triangles, an index out of range, a
// repeated index, a non-finite coordinate, a degenerate triangle (area below 1e-10 of its
// longest edge squared), a duplicate triangle, a non-manifold edge, inconsistent winding,
// and vertices used by no triangle.
Status buildSheetTopology(std::span<const Vec3> positions, std::span<const std::array<uint32_t, 3>> triangles,
                          SheetTopology* out);

}  // namespace crease
