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

#include "ecs/field.hpp"
#include "ecs/vec.hpp"

namespace crease {

struct StencilStore {
  // Hot: read and written by every sweep.
  std::vector<std::array<uint32_t, 4>> particles;  // global indices (x0, x1, x2, x3)
  std::vector<Vec4f> K;                            // Bergou's cotangent weights (dimensionless), aligned
  std::vector<float> compliance;                   // alpha_b = (A0 + A1) / B_eff, m/N
  std::vector<float> lambdaX, lambdaY, lambdaZ;    // XPBD multiplier of the vector constraint
  // 1: the stencil bends along its normal only (its sheet's stretch is compliant and the method
  // not plain PBD: SheetRecord::bendsAlongNormal). Set by the bake, for the solve only (stale
  // between a sheet's addition or removal, or a change of method, and the next bake); empty
  // when no stencil does.
  std::vector<uint8_t> alongNormal;

  // Rest state: only when some sheet has plasticity, damage or a rest mesh that is not flat
  // (DESIGN 1.4); empty otherwise, and then every rest vector is zero.
  std::vector<Vec3f> restVector;        // r_p in the bisector frame (t, m, t x m), m
  std::vector<float> hingeHeight;       // d = (A0 + A1) / |e0| of the rest triangles, m
  std::vector<float> plasticCurvature;  // k_p, 1/m (starts at the rest mesh's own curvature)
  std::vector<float> restCurvature;     // k_p at creation, 1/m (to count what yielded)
  std::vector<float> plasticIncrement;  // |dk_p| of the last substep, 1/m (plasticity -> damage)
  std::vector<float> damage;            // delta >= 0, never decreases
  std::vector<float> baseCompliance;    // alpha_b at delta = 0, m/N
  std::vector<uint32_t> sheet;          // owning sheet (the plastic systems run per sheet)

  // f(kind, s.field...) for every field, the same field of each store given (ecs/field.hpp).
  // Damage changes the compliance, so it is state.
  template <class F, class... S>
  static void forEachField(F&& f, S&... s) {
    f(Field::kStructure, s.particles...), f(Field::kStructure, s.K...), f(Field::kState, s.compliance...);
    f(Field::kStructure, s.lambdaX...), f(Field::kStructure, s.lambdaY...), f(Field::kStructure, s.lambdaZ...);
    f(Field::kStructure, s.alongNormal...);
    f(Field::kState, s.restVector...), f(Field::kStructure, s.hingeHeight...), f(Field::kState, s.plasticCurvature...);
    f(Field::kStructure, s.restCurvature...), f(Field::kState, s.plasticIncrement...), f(Field::kState, s.damage...);
    f(Field::kStructure, s.baseCompliance...), f(Field::kStructure, s.sheet...);
  }

  bool hasRestState() const { return !restVector.empty(); }

  size_t size() const { return particles.size(); }
};

}  // namespace crease
