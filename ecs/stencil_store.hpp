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
  // Hot: read and written by every sweep.
  std::vector<std::array<uint32_t, 4>> particles;  // global indices (x0, x1, x2, x3)
  std::vector<Vec4f> K;                            // Bergou's cotangent weights (dimensionless), aligned
  std::vector<float> compliance;                   // alpha_b = (A0 + A1) / B_eff, m/N
  std::vector<float> lambdaX, lambdaY, lambdaZ;    // XPBD multiplier of the vector constraint

  size_t size() const { return particles.size(); }
  void reserve(size_t n) {
    particles.reserve(n);
    K.reserve(n);
    compliance.reserve(n);
    lambdaX.reserve(n);
    lambdaY.reserve(n);
    lambdaZ.reserve(n);
  }
};

}  // namespace crease
