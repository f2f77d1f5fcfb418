#pragma once
// Bending stencils (one per interior edge), structure of arrays.
//
//            x2
//           /  \        triangle 0 = (x0, x1, x2)
//          /    \       triangle 1 = (x1, x0, x3)
//        x0 ---- x1     hinge e0 = x1 - x0
//          \    /
//           \  /
//            x3
#include <array>
#include <vector>

#include "ecs/vec.hpp"

namespace crease {

struct StencilStore {
  std::vector<std::array<uint32_t, 4>> particles;  // global indices (x0, x1, x2, x3)
  std::vector<std::array<float, 4>> K;             // Bergou's cotangent weights, 1/m^0 (dimensionless)
  std::vector<float> areaSum;                      // A0 + A1 of the rest triangles, m^2
  std::vector<float> restHingeLength;              // |e0| at rest, m
  std::vector<float> compliance;                   // alpha_b = (A0 + A1) / B_eff, m/N
  std::vector<Vec3f> lambda;                       // XPBD multiplier (vector constraint)

  size_t size() const { return particles.size(); }
  void reserve(size_t n) {
    particles.reserve(n);
    K.reserve(n);
    areaSum.reserve(n);
    restHingeLength.reserve(n);
    compliance.reserve(n);
    lambda.reserve(n);
  }
};

}  // namespace crease
