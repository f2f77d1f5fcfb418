#pragma once
// The global step (DESIGN 1.3.1; docs/global_step.md): two blocks, each a sparse matrix
// factored once and solved at the start of every iteration.
// Tension (Projective Dynamics' stretch matrix): H_s = M + h^2 k_s D^T D,
//     H_s dx = -(M u_s + h^2 grad E_s(x)), u_s += dx (its own correction over the substep).
// Bending (every Bergou constraint C_b = J x - r, XPBD in primal form, multipliers lambda_b):
//     H_b = M + J^T c J, c = diag(h^2 / alpha_b), H_b dx = J^T b~, b~ = -(c C_b + lambda_b).
// A particle the solver may not move keeps its row with its couplings zeroed, so a release,
// damage or a new h changes the values, never the pattern: a numeric factorization (counted).
// Pins and new handles rebake, which analyses both anew. Double, serial: the same bits at any
// thread count.
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <iostream>  // Eigen's MetisSupport writes to std::cerr without including it
#include <Eigen/MetisSupport>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "ecs/edge_store.hpp"
#include "ecs/particle_store.hpp"
#include "ecs/stencil_store.hpp"

namespace crease {

// The fill-reducing ordering of a factor: METIS's nested dissection or Eigen's approximate
// minimum degree, whichever leaves L sparser (measured: nested dissection 29% to 35% fewer
// nonzeros at 128^2 to 256^2, minimum degree 12% to 20% fewer on a 250-particle strip). L's
// nonzeros are what every solve reads. Both are deterministic (METIS seeds its own generator).
struct SparserOrdering {
  using PermutationType = Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int>;
  template <typename MatrixType>
  void operator()(const MatrixType& a, PermutationType& pinv) {
    PermutationType amd;
    Eigen::AMDOrdering<int>()(a, amd);
    Eigen::MetisOrdering<int>()(a, pinv);
    if (fill(a, amd) <= fill(a, pinv)) pinv = amd;
  }

 private:
  template <typename MatrixType>
  static Eigen::Index fill(const MatrixType& a, const PermutationType& pinv) {
    Eigen::SparseMatrix<double> permuted(a.rows(), a.cols());
    permuted.selfadjointView<Eigen::Lower>() = a.template selfadjointView<Eigen::Lower>().twistedBy(pinv.inverse());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>> symbolic;
    symbolic.analyzePattern(permuted);
    return symbolic.matrixL().nestedExpression().nonZeros();
  }
};

struct GlobalStep {
  using Matrix = Eigen::SparseMatrix<double>;
  using Factor = Eigen::SimplicialLDLT<Matrix, Eigen::Lower, SparserOrdering>;

  // What the blocks cover (buildGlobalStep, from the bake).
  std::vector<int32_t> rowOf;        // per particle: its unknown, or -1
  std::vector<uint32_t> particleOf;  // per unknown: its particle
  std::vector<uint32_t> edges;       // the covered edges (edge store indices)
  std::vector<double> edgeStiffness; // per covered edge: h^2 k_s, kg
  uint32_t stencilBegin = 0, stencilEnd = 0;  // the covered stencils: a range of the store

  // The factors, and the values they were factored for.
  std::unique_ptr<Factor> tension, bending;  // Eigen's factors cannot be moved: held by pointer
  std::vector<float> factoredInverseMass;  // per unknown, 1/kg
  std::vector<double> mass;                // per unknown: 1 / factoredInverseMass (1 where fixed), kg
  std::vector<float> factoredCompliance;   // per covered stencil, m/N
  std::vector<double> bendStiffness;       // per covered stencil: c = h^2 / alpha_b, kg
  float factoredH = 0;                     // s
  int64_t factorizations = 0;              // numeric factorizations, both blocks counted, over every bake

  // The substep's state and scratch (rows: unknowns, or covered stencils for lambda), a row's
  // x, y and z side by side: the solve reads each factor once for all three.
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  Rows tensionSum, lambda, rhs, dx, bendRhs, scratch;

  bool active() const { return !particleOf.empty(); }
};

// A sheet the blocks cover: its particles and its tension stiffness h^2 k_s (kg).
struct GlobalSheet {
  uint32_t particleBegin = 0, particleEnd = 0;
  double tensionStiffness = 0;
};

// Sets what the blocks cover: the sheets' particles and edges, and the stencil range
// [stencilBegin, stencilEnd) (all of the sheets' stencils); drops the factors (not their count).
void buildGlobalStep(GlobalStep& g, std::span<const GlobalSheet> sheets, size_t particleCount, const EdgeStore& es,
                     uint32_t stencilBegin, uint32_t stencilEnd);

// Factors what changed since the last call (inverse masses, compliances, h) and zeroes the
// substep's corrections and multipliers. Call at the start of every substep.
void beginGlobalSubstep(GlobalStep& g, const ParticleStore& ps, const EdgeStore& es, const StencilStore& ss, float h);

void solveTensionBlock(GlobalStep& g, const EdgeStore& es, ParticleStore& ps);
void solveBendingBlock(GlobalStep& g, const StencilStore& ss, ParticleStore& ps);

}  // namespace crease
