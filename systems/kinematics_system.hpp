#pragma once
// Kinematics (DESIGN 1.1 step 1): keyframed boxes and handle-driven particles are
// moved to their positions at the end of the substep before anything else sees them.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "ecs/particle_store.hpp"

namespace crease {

struct KeyframeF {
  float time;   // s
  Vec3f offset; // m
};

// Linear interpolation between keys; holds the first value before the first key and the
// last value after the last key (DESIGN 3.3). Keys are sorted by time.
inline Vec3f evaluateKeys(const std::vector<KeyframeF>& keys, double t) {
  if (keys.empty()) return Vec3f::Zero();
  if (t <= keys.front().time) return keys.front().offset;
  if (t >= keys.back().time) return keys.back().offset;
  const auto next = std::upper_bound(keys.begin(), keys.end(), t, [](double v, const KeyframeF& k) { return v < k.time; });
  const auto prev = next - 1;
  const double span = double(next->time) - double(prev->time);
  const float u = span > 0 ? float((t - prev->time) / span) : 1.0f;
  return prev->offset + u * (next->offset - prev->offset);
}

struct HandleState {
  std::vector<uint32_t> particles;       // global indices
  std::vector<Vec3f> anchor;             // where each is driven to at a zero offset, m
  std::vector<float> releasedInverseMass;  // inverse masses to restore at release, 1/kg
  std::vector<KeyframeF> keys;
  double release;                        // s
  uint8_t driving = 1;  // 1 while driving, 0 once released (a byte: snapshots copy it)
};

// Drives each active handle's particles to anchor + offset(tEnd); releases handles whose
// time has come, giving their particles back their inverse mass.
inline void driveHandles(ParticleStore& ps, std::vector<HandleState>& handles, double tEnd) {
  for (HandleState& h : handles) {
    if (!h.driving) continue;
    if (tEnd > h.release) {
      for (size_t k = 0; k < h.particles.size(); ++k) ps.setInverseMass(h.particles[k], h.releasedInverseMass[k]);
      h.driving = 0;
      continue;
    }
    const Vec3f offset = evaluateKeys(h.keys, tEnd);
    for (size_t k = 0; k < h.particles.size(); ++k) ps.p(h.particles[k]) = h.anchor[k] + offset;
  }
}

}  // namespace crease
