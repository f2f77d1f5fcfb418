#include "systems/plasticity_system.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "systems/bending_kernel.hpp"

namespace crease {

void applyPlasticity(StencilStore& ss, const ParticleStore& ps, const std::vector<PlasticMaterial>& materials,
                     size_t begin, size_t end) {
  for (size_t s = begin; s < end; ++s) {
    ss.plasticIncrement[s] = 0.0f;
    const PlasticMaterial& mat = materials[ss.sheet[s]];
    if (!mat.plasticity || mat.held) continue;
    const auto [i0, i1, i2, i3] = ss.particles[s];
    const float d = ss.hingeHeight[s];
    const float theta =
        bisectorFrame<float>(ps.position[i0], ps.position[i1], ps.position[i2], ps.position[i3], ss.plasticCurvature[s] * d)
            .theta;
    const float elastic = theta / d - ss.plasticCurvature[s];
    if (std::abs(elastic) <= mat.yieldCurvature) continue;
    const float dk = (std::abs(elastic) - mat.yieldCurvature) * (elastic > 0 ? 1.0f : -1.0f);
    // A fold cannot pass flat (+-pi): the rest angle is kept inside it.
    const float limit = float(std::numbers::pi) / d;
    const float kp = std::clamp(ss.plasticCurvature[s] + dk, -limit, limit);
    ss.plasticIncrement[s] = std::abs(kp - ss.plasticCurvature[s]);
    ss.plasticCurvature[s] = kp;
    const auto& K = ss.K[s];
    const Vec3d r = foldedRestVector<double>({K[0], K[1], K[2], K[3]}, ps.rest[i0].cast<double>(),
                                             ps.rest[i1].cast<double>(), ps.rest[i2].cast<double>(),
                                             ps.rest[i3].cast<double>(), double(kp) * double(d));
    ss.restVector[s] = r.cast<float>();
  }
}

void applyDamage(StencilStore& ss, const std::vector<PlasticMaterial>& materials, size_t begin, size_t end) {
  for (size_t s = begin; s < end; ++s) {
    const PlasticMaterial& mat = materials[ss.sheet[s]];
    if (!mat.damage || ss.plasticIncrement[s] == 0.0f) continue;
    ss.damage[s] += ss.plasticIncrement[s] / mat.yieldCurvature;
    ss.compliance[s] = ss.baseCompliance[s] * (1.0f + mat.weakening * ss.damage[s]);
  }
}

}  // namespace crease
