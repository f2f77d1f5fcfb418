#pragma once
// Plasticity and damage (DESIGN 1.4; Narain, Pfaff, O'Brien 2013, as used by Miyaguchi,
// Atsuta, Mukai 2019). A hinge's strain tensor is rank one, so one scalar per stencil holds
// it exactly: the curvature k = theta / d (d: mean height of the rest triangles over the
// hinge).
//
// Plasticity, after each substep's solve: k_e = k - k_p; where |k_e| > kappa, return to the
// yield surface: dk_p = (|k_e| - kappa) sign(k_e), k_p += dk_p, and refresh the rest vector
// r_p of the hinge folded to theta_p = k_p d.
// Damage, after plasticity: delta += |dk_p| / kappa, B_eff = B / (1 + gamma delta), so the
// stencil's compliance is alpha_0 (1 + gamma delta).
#include <cstdint>
#include <vector>

#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"

namespace crease {

struct PlasticMaterial {
  float yieldCurvature;  // kappa, 1/m
  float weakening;       // gamma
  bool plasticity, damage;
  bool held = false;  // its sheet sleeps: its stencils are left as they are
};

// `materials` is indexed by the stencils' owning sheet; stencils [begin, end).
void applyPlasticity(StencilStore& ss, const ParticleStore& ps, const std::vector<PlasticMaterial>& materials,
                     size_t begin, size_t end);
void applyDamage(StencilStore& ss, const std::vector<PlasticMaterial>& materials, size_t begin, size_t end);

}  // namespace crease
