#pragma once
// Bending (DESIGN 1.3): Bergou's isometric model as the linear vector constraint
// C = v(x) - r with r = 0 (flat rest state), over a range of the stencil store (its normal
// part only on sheets whose stretch the solve lets comply: projectBendingAlongNormal).
#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"
#include "systems/bending_kernel.hpp"

namespace crease {

// One projection of stencil s: along its normal only where its sheet's stretch complies.
inline void projectStencil(const StencilStore& ss, size_t s, float* x0, float* x1, float* x2, float* x3, const float* w,
                           const float* r, float alphaTilde, float* lambda) {
  if (!ss.alongNormal.empty() && ss.alongNormal[s])
    projectBendingAlongNormal<float>(x0, x1, x2, x3, ss.K[s].data(), w, r, alphaTilde, lambda);
  else
    projectBending<float>(x0, x1, x2, x3, ss.K[s].data(), w, r, alphaTilde, lambda);
}

inline void solveBending(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec4f* p = ps.predicted.data();
  const float zero[3] = {0.0f, 0.0f, 0.0f};
  for (size_t s = begin; s < end; ++s) {
    const auto [i0, i1, i2, i3] = ss.particles[s];
    const float w[4] = {p[i0][3], p[i1][3], p[i2][3], p[i3][3]};
    float lambda[3] = {ss.lambdaX[s], ss.lambdaY[s], ss.lambdaZ[s]};
    projectStencil(ss, s, p[i0].data(), p[i1].data(), p[i2].data(), p[i3].data(), w, zero, ss.compliance[s] * invH2,
                   lambda);
    ss.lambdaX[s] = lambda[0], ss.lambdaY[s] = lambda[1], ss.lambdaZ[s] = lambda[2];
  }
}

// Sweep with a rest state (DESIGN 1.3): C = v(x) - F_m(x) r_p, the rest vector turned into
// the bisector frame of the current positions, held fixed during the projection.
inline void solveBendingWithRest(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec4f* p = ps.predicted.data();
  for (size_t s = begin; s < end; ++s) {
    const auto [i0, i1, i2, i3] = ss.particles[s];
    const Vec3f& rp = ss.restVector[s];
    float r[3] = {0.0f, 0.0f, 0.0f};
    if (rp.x() != 0.0f || rp.y() != 0.0f || rp.z() != 0.0f) {
      const BisectorFrame<float> f =
          bisectorFrame<float>(ps.p(i0), ps.p(i1), ps.p(i2), ps.p(i3), ss.plasticCurvature[s] * ss.hingeHeight[s]);
      const Vec3f world = rp.x() * f.t + rp.y() * f.m + rp.z() * f.b;
      r[0] = world.x(), r[1] = world.y(), r[2] = world.z();
    }
    const float w[4] = {p[i0][3], p[i1][3], p[i2][3], p[i3][3]};
    float lambda[3] = {ss.lambdaX[s], ss.lambdaY[s], ss.lambdaZ[s]};
    projectStencil(ss, s, p[i0].data(), p[i1].data(), p[i2].data(), p[i3].data(), w, r, ss.compliance[s] * invH2, lambda);
    ss.lambdaX[s] = lambda[0], ss.lambdaY[s] = lambda[1], ss.lambdaZ[s] = lambda[2];
  }
}

// The same sweep eight stencils at a time with AVX2, bit-identical to solveBending.
// Only call where cpuHasAvx2() (systems/simd.hpp).
void solveBendingAvx2(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2);

}  // namespace crease
