#include "systems/global_step_system.hpp"

#include <cassert>

#include "systems/bending_kernel.hpp"

namespace crease {
namespace {

using Triplet = Eigen::Triplet<double>;

// Adds c * a a^T over the unknowns of `particles` for the free ones; a fixed one's entries are
// added as zeros, so the pattern does not depend on which particles are free.
template <size_t N>
void addCoupling(const GlobalStep& g, const std::array<uint32_t, N>& particles, const std::array<double, N>& a,
                 double c, std::vector<Triplet>& t) {
  for (size_t i = 0; i < N; ++i) {
    const int32_t ri = g.rowOf[particles[i]];
    const bool fi = g.factoredInverseMass[ri] > 0;
    for (size_t j = 0; j < N; ++j) {
      const int32_t rj = g.rowOf[particles[j]];
      const bool fj = g.factoredInverseMass[rj] > 0;
      t.emplace_back(ri, rj, fi && fj ? c * a[i] * a[j] : 0.0);
    }
  }
}

void factor(GlobalStep& g, std::unique_ptr<GlobalStep::Factor>& f, std::vector<Triplet>& t) {
  const int n = int(g.particleOf.size());
  for (int r = 0; r < n; ++r) t.emplace_back(r, r, g.mass[r]);
  GlobalStep::Matrix h(n, n);
  h.setFromTriplets(t.begin(), t.end());
  if (!f) {
    f = std::make_unique<GlobalStep::Factor>();
    f->analyzePattern(h);
  }
  f->factorize(h);
  // H is symmetric positive definite by construction (M > 0 on the diagonal, c a^T a added).
  assert(f->info() == Eigen::Success && f->permutationP().size() == n);
  ++g.factorizations;
}

void factorTension(GlobalStep& g, const EdgeStore& es) {
  std::vector<Triplet> t;
  t.reserve(4 * g.edges.size() + g.particleOf.size());
  for (size_t k = 0; k < g.edges.size(); ++k)
    addCoupling<2>(g, es.particles[g.edges[k]], {1.0, -1.0}, g.edgeStiffness[k], t);
  factor(g, g.tension, t);
}

void factorBending(GlobalStep& g, const StencilStore& ss, float h) {
  std::vector<Triplet> t;
  t.reserve(16 * size_t(g.stencilEnd - g.stencilBegin) + g.particleOf.size());
  const double h2 = double(h) * double(h);
  for (uint32_t s = g.stencilBegin; s < g.stencilEnd; ++s) {
    const Vec4f& K = ss.K[s];
    const double c = g.bendStiffness[s - g.stencilBegin] = h2 / double(ss.compliance[s]);
    addCoupling<4>(g, ss.particles[s], {K[0], K[1], K[2], K[3]}, c, t);
  }
  factor(g, g.bending, t);
}

// x = H^-1 b with H = P^T L D L^T P, for x, y and z in one pass over L each way (Eigen's own
// solve passes over L once per column; L is the solve's memory traffic).
void solve(const GlobalStep::Factor& f, const GlobalStep::Rows& b, GlobalStep::Rows& x, GlobalStep::Rows& scratch) {
  const auto& L = f.matrixL().nestedExpression();  // strictly lower, unit diagonal implied
  const int* start = L.outerIndexPtr();
  const int* row = L.innerIndexPtr();
  const double* value = L.valuePtr();
  const auto& perm = f.permutationP().indices();
  const auto& d = f.vectorD();
  const Eigen::Index n = b.rows();
  for (Eigen::Index i = 0; i < n; ++i) scratch.row(perm[i]) = b.row(i);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::RowVector3d xj = scratch.row(j);
    for (int p = start[j]; p < start[j + 1]; ++p) scratch.row(row[p]) -= value[p] * xj;
  }
  for (Eigen::Index j = 0; j < n; ++j) scratch.row(j) /= d[j];
  for (Eigen::Index j = n; j-- > 0;) {
    Eigen::RowVector3d xj = scratch.row(j);
    for (int p = start[j]; p < start[j + 1]; ++p) xj -= value[p] * scratch.row(row[p]);
    scratch.row(j) = xj;
  }
  for (Eigen::Index i = 0; i < n; ++i) x.row(i) = scratch.row(perm[i]);
}

}  // namespace

void buildGlobalStep(GlobalStep& g, std::span<const GlobalSheet> sheets, size_t particleCount, const EdgeStore& es,
                     uint32_t stencilBegin, uint32_t stencilEnd) {
  const int64_t factorizations = g.factorizations;
  g = GlobalStep{};
  g.factorizations = factorizations;
  if (sheets.empty()) return;
  g.rowOf.assign(particleCount, -1);
  std::vector<double> stiffnessOf(particleCount, 0.0);
  for (const GlobalSheet& s : sheets)
    for (uint32_t i = s.particleBegin; i < s.particleEnd; ++i) {
      g.rowOf[i] = int32_t(g.particleOf.size());
      g.particleOf.push_back(i);
      stiffnessOf[i] = s.tensionStiffness;
    }
  for (uint32_t e = 0; e < es.size(); ++e)
    if (g.rowOf[es.particles[e][0]] >= 0) {
      g.edges.push_back(e);
      g.edgeStiffness.push_back(stiffnessOf[es.particles[e][0]]);
    }
  g.stencilBegin = stencilBegin;
  g.stencilEnd = stencilEnd;
  const size_t n = g.particleOf.size(), stencils = stencilEnd - stencilBegin;
  g.factoredInverseMass.assign(n, 0.0f);
  g.mass.assign(n, 1.0);
  g.factoredCompliance.assign(stencils, 0.0f);
  g.bendStiffness.assign(stencils, 0.0);
  g.tensionSum.setZero(n, 3);
  g.rhs.setZero(n, 3);
  g.dx.setZero(n, 3);
  g.scratch.setZero(n, 3);
  g.lambda.setZero(stencils, 3);
  g.bendRhs.setZero(stencils, 3);
}

void beginGlobalSubstep(GlobalStep& g, const ParticleStore& ps, const EdgeStore& es, const StencilStore& ss, float h) {
  bool masses = !g.tension;
  for (size_t r = 0; r < g.particleOf.size(); ++r)
    if (const float w = ps.inverseMass(g.particleOf[r]); w != g.factoredInverseMass[r]) {
      g.factoredInverseMass[r] = w;
      g.mass[r] = w > 0 ? 1.0 / double(w) : 1.0;  // a fixed row is decoupled: any mass will do
      masses = true;
    }
  bool bending = masses || !g.bending || h != g.factoredH;
  for (uint32_t s = g.stencilBegin; s < g.stencilEnd; ++s)
    if (const float a = ss.compliance[s]; a != g.factoredCompliance[s - g.stencilBegin]) {
      g.factoredCompliance[s - g.stencilBegin] = a;
      bending = true;
    }
  g.factoredH = h;
  if (masses) factorTension(g, es);
  if (bending) factorBending(g, ss, h);
  g.tensionSum.setZero();
  g.lambda.setZero();
}

void solveTensionBlock(GlobalStep& g, const EdgeStore& es, ParticleStore& ps) {
  // rhs = -(M u_s + h^2 grad E_s(x)) over the free unknowns.
  for (size_t r = 0; r < g.particleOf.size(); ++r) g.rhs.row(r) = -g.mass[r] * g.tensionSum.row(r);
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const auto [a, b] = es.particles[g.edges[k]];
    const Vec3d d = (ps.p(a).cast<double>() - ps.p(b).cast<double>());
    const double l = d.norm();
    if (!(l > 0)) continue;
    const Vec3d f = (g.edgeStiffness[k] * (l - double(es.restLength[g.edges[k]])) / l) * d;
    g.rhs.row(g.rowOf[a]) -= f.transpose();
    g.rhs.row(g.rowOf[b]) += f.transpose();
  }
  for (size_t r = 0; r < g.particleOf.size(); ++r)
    if (!(g.factoredInverseMass[r] > 0)) g.rhs.row(r).setZero();
  solve(*g.tension, g.rhs, g.dx, g.scratch);
  for (size_t r = 0; r < g.particleOf.size(); ++r) {
    if (!(g.factoredInverseMass[r] > 0)) continue;
    g.tensionSum.row(r) += g.dx.row(r);
    ps.p(g.particleOf[r]) += g.dx.row(r).transpose().cast<float>();
  }
}

void solveBendingBlock(GlobalStep& g, const StencilStore& ss, ParticleStore& ps) {
  g.rhs.setZero();
  // b~ = -(c C_b + lambda_b) per stencil, and rhs = J^T b~ over the free unknowns.
  for (uint32_t s = g.stencilBegin; s < g.stencilEnd; ++s) {
    const auto& q = ss.particles[s];
    const Vec4f& K = ss.K[s];
    Vec3d c = Vec3d::Zero();
    for (int i = 0; i < 4; ++i) c += double(K[i]) * ps.p(q[i]).cast<double>();
    if (ss.hasRestState()) {
      const Vec3f& rp = ss.restVector[s];
      if (rp.x() != 0.0f || rp.y() != 0.0f || rp.z() != 0.0f) {
        const BisectorFrame<float> f = bisectorFrame<float>(ps.p(q[0]), ps.p(q[1]), ps.p(q[2]), ps.p(q[3]),
                                                            ss.plasticCurvature[s] * ss.hingeHeight[s]);
        c -= (rp.x() * f.t + rp.y() * f.m + rp.z() * f.b).cast<double>();
      }
    }
    const size_t k = s - g.stencilBegin;
    g.bendRhs.row(k) = -(g.bendStiffness[k] * c.transpose() + g.lambda.row(k));
    for (int i = 0; i < 4; ++i) {
      const int32_t r = g.rowOf[q[i]];
      if (g.factoredInverseMass[r] > 0) g.rhs.row(r) += double(K[i]) * g.bendRhs.row(k);
    }
  }
  solve(*g.bending, g.rhs, g.dx, g.scratch);
  for (size_t r = 0; r < g.particleOf.size(); ++r)
    if (!(g.factoredInverseMass[r] > 0)) g.dx.row(r).setZero();
  // dlambda = b~ - c J dx.
  for (uint32_t s = g.stencilBegin; s < g.stencilEnd; ++s) {
    const auto& q = ss.particles[s];
    const Vec4f& K = ss.K[s];
    Eigen::RowVector3d jdx = Eigen::RowVector3d::Zero();
    for (int i = 0; i < 4; ++i) jdx += double(K[i]) * g.dx.row(g.rowOf[q[i]]);
    const size_t k = s - g.stencilBegin;
    g.lambda.row(k) += g.bendRhs.row(k) - g.bendStiffness[k] * jdx;
  }
  for (size_t r = 0; r < g.particleOf.size(); ++r)
    if (g.factoredInverseMass[r] > 0) ps.p(g.particleOf[r]) += g.dx.row(r).transpose().cast<float>();
}

}  // namespace crease
