#include "systems/jacobi_system.hpp"

#include "systems/bending_system.hpp"
#include "systems/distance_kernel.hpp"

namespace crease {

void jacobiStretchCorrections(EdgeStore& es, const ParticleStore& ps, size_t begin, size_t end, float invH2,
                              Vec3f* delta) {
  for (size_t e = begin; e < end; ++e) {
    const auto [a, b] = es.particles[e];
    Vec3f pa = ps.p(a), pb = ps.p(b);
    const float alphaTilde = es.compliant() ? es.compliance[e] * invH2 : 0.0f;
    const float lambda = es.compliant() ? es.lambda[e] : 0.0f;
    const float dl = projectDistance<float>(pa.data(), pb.data(), ps.inverseMass(a), ps.inverseMass(b), es.restLength[e],
                                            alphaTilde, lambda);
    if (es.compliant()) es.lambda[e] += dl;
    delta[2 * e] = pa - ps.p(a);
    delta[2 * e + 1] = pb - ps.p(b);
  }
}

void jacobiBendCorrections(StencilStore& ss, const ParticleStore& ps, size_t begin, size_t end, float invH2,
                           Vec3f* delta) {
  const float zero[3] = {0.0f, 0.0f, 0.0f};
  for (size_t s = begin; s < end; ++s) {
    const auto& idx = ss.particles[s];
    Vec3f x[4];
    float w[4];
    for (int v = 0; v < 4; ++v) x[v] = ps.p(idx[v]), w[v] = ps.inverseMass(idx[v]);
    float lambda[3] = {ss.lambdaX[s], ss.lambdaY[s], ss.lambdaZ[s]};
    projectStencil(ss, s, x[0].data(), x[1].data(), x[2].data(), x[3].data(), w, zero, ss.compliance[s] * invH2, lambda);
    ss.lambdaX[s] = lambda[0], ss.lambdaY[s] = lambda[1], ss.lambdaZ[s] = lambda[2];
    for (int v = 0; v < 4; ++v) delta[4 * s + v] = x[v] - ps.p(idx[v]);
  }
}

void jacobiApply(ParticleStore& ps, const JacobiAdjacency& adj, const Vec3f* delta, size_t begin, size_t end,
                 float omega) {
  for (size_t i = begin; i < end; ++i) {
    const uint32_t first = adj.start[i], last = adj.start[i + 1];
    if (first == last) continue;
    Vec3f sum = Vec3f::Zero();
    for (uint32_t k = first; k < last; ++k) sum += delta[adj.slot[k]];
    ps.p(i) += (omega / float(last - first)) * sum;
  }
}

}  // namespace crease
