#pragma once
// Coarse correction (README "Coarse correction"): a second, coarse level for the solve of a
// flat inextensible sheet's edges. Gauss-Seidel carries a correction a few edges a sweep, so a
// load a whole region carries in its plane (the arm of an L hanging from its root) converges
// only over hundreds of sweeps. Once a substep, halfway through its iterations, the sheet's
// particles move by a bilinear field over its rest plane, dx_i = sum_k phi_k(rest_i) X_k on
// a grid of nodes kCoarseSpacing mean edges apart (at most kCoarseNodesPerSide a side), whose
// node displacements X take one Gauss-Newton step of
//   min  sum_i m_i |dx_i|^2 + kappa sum_e (C_e + grad C_e . dx)^2,   C_e = |x_a - x_b| - L_e,
// kappa = kCoarseStiffness times the sheet's mean particle mass: a step the size of the error
// in the smooth part, and little more (stiffer, it overshoots: README). The iterations after
// it smooth what the grid cannot represent. A node under a particle that is pinned, driven or
// in a box or self contact this substep stays put, so that particle does not move and the
// correction never pushes into a box or through a layer. Serial, in the edge store's order:
// the same bits at any thread count. Costs a pass over the sheet's edges and particles and a
// dense Cholesky factorisation of at most 3 x 81 unknowns a substep.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Dense>

#include "ecs/edge_store.hpp"
#include "ecs/particle_store.hpp"
#include "systems/box_collision_system.hpp"
#include "systems/self_collision_system.hpp"

namespace crease {

inline constexpr float kCoarseSpacing = 5.0f;  // mean rest edges between nodes, at least
inline constexpr int kCoarseNodesPerSide = 9;
inline constexpr double kCoarseStiffness = 100.0;

// One flat sheet's grid, built at bake.
struct CoarseGrid {
  uint32_t begin = 0, end = 0;               // the sheet's particles
  uint32_t nodes = 0;                        // those under some particle
  std::vector<std::array<uint32_t, 4>> node;  // per particle (from begin): its cell's corners
  std::vector<std::array<float, 4>> weight;   // their bilinear weights, summing to one
  std::vector<uint32_t> edges;               // its edges in the edge store, in store order
  double kappa = 0;                          // kg
  double maxStep = 0;                        // m, the most a particle moves
};

// A grid for the sheet's particles [begin, end) if its rest shape is flat (within a
// thousandth of its size); none (nodes == 0) otherwise. Its edges are left empty.
CoarseGrid buildCoarseGrid(const ParticleStore& ps, uint32_t begin, uint32_t end, float meanEdgeLength,
                           float maxStep);

// Reused between substeps, so a correction allocates nothing.
struct CoarseScratch {
  std::vector<uint8_t> fixedParticle;
  std::vector<int32_t> freeNode;  // compact index, or -1
  Eigen::MatrixXd matrix;
  Eigen::VectorXd rhs;
  Eigen::LLT<Eigen::MatrixXd> llt;
};

// The correction of one sheet (above).
void applyCoarseCorrection(ParticleStore& ps, const EdgeStore& es, const CoarseGrid& grid,
                           std::span<const BoxContact> boxContacts, std::span<const SelfContact> selfContacts,
                           CoarseScratch& scratch);

}  // namespace crease
