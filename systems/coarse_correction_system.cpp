#include "systems/coarse_correction_system.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace crease {

CoarseGrid buildCoarseGrid(const ParticleStore& ps, uint32_t begin, uint32_t end, float meanEdgeLength,
                           float maxStep) {
  CoarseGrid g;
  g.begin = begin, g.end = end;
  g.maxStep = maxStep;
  const size_t n = end - begin;
  if (n < 3 || !(meanEdgeLength > 0)) return g;
  // The rest plane: its normal is the narrowest principal axis of the rest positions; the grid
  // runs along the world axis that lies most in it (a sheet in the x-z plane gets an x-z grid).
  Vec3d centre = Vec3d::Zero();
  for (uint32_t i = begin; i < end; ++i) centre += ps.rest[i].cast<double>();
  centre /= double(n);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (uint32_t i = begin; i < end; ++i) {
    const Vec3d r = ps.rest[i].cast<double>() - centre;
    covariance += r * r.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(covariance);  // eigenvalues ascending
  const Vec3d normal = axes.eigenvectors().col(0);
  int along = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(normal[k]) < std::abs(normal[along])) along = k;
  const Vec3d u = (Vec3d::Unit(along) - normal[along] * normal).normalized(), v = normal.cross(u);
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY}, height = 0;
  for (uint32_t i = begin; i < end; ++i) {
    const Vec3d r = ps.rest[i].cast<double>() - centre;
    const double s[2] = {u.dot(r), v.dot(r)};
    for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], s[k]), hi[k] = std::max(hi[k], s[k]);
    height = std::max(height, std::abs(normal.dot(r)));
  }
  const double size = std::max(hi[0] - lo[0], hi[1] - lo[1]);
  if (!(height <= 1e-3 * size)) return g;  // curved at rest: no grid
  const double spacing = std::max(double(kCoarseSpacing) * meanEdgeLength, size / (kCoarseNodesPerSide - 2));
  int side[2];
  for (int k = 0; k < 2; ++k) side[k] = std::min(int((hi[k] - lo[k]) / spacing) + 2, kCoarseNodesPerSide);
  std::vector<int32_t> compact(size_t(side[0]) * size_t(side[1]), -1);
  g.node.resize(n);
  g.weight.resize(n);
  for (uint32_t i = begin; i < end; ++i) {
    const Vec3d r = ps.rest[i].cast<double>() - centre;
    int cell[2];
    double f[2];
    const double s[2] = {u.dot(r), v.dot(r)};
    for (int k = 0; k < 2; ++k) {
      const double x = (s[k] - lo[k]) / spacing;
      cell[k] = std::clamp(int(x), 0, side[k] - 2);
      f[k] = std::clamp(x - cell[k], 0.0, 1.0);
    }
    const int corner[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
    for (int c = 0; c < 4; ++c) {
      const size_t at = size_t(cell[0] + corner[c][0]) + size_t(side[0]) * size_t(cell[1] + corner[c][1]);
      if (compact[at] < 0) compact[at] = int32_t(g.nodes++);
      g.node[i - begin][c] = uint32_t(compact[at]);
      g.weight[i - begin][c] =
          float((corner[c][0] ? f[0] : 1 - f[0]) * (corner[c][1] ? f[1] : 1 - f[1]));
    }
  }
  double mass = 0;
  size_t free = 0;
  for (uint32_t i = begin; i < end; ++i)
    if (ps.inverseMass(i) > 0) mass += 1.0 / double(ps.inverseMass(i)), ++free;
  g.kappa = free > 0 ? kCoarseStiffness * mass / double(free) : 0;
  return g;
}

void applyCoarseCorrection(ParticleStore& ps, const EdgeStore& es, const CoarseGrid& grid,
                           std::span<const BoxContact> boxContacts, std::span<const SelfContact> selfContacts,
                           CoarseScratch& scratch) {
  if (grid.nodes == 0 || !(grid.kappa > 0)) return;
  const uint32_t begin = grid.begin, n = grid.end - grid.begin;
  const auto inSheet = [&](uint32_t i) { return i >= begin && i < grid.end; };
  // Particles that must not move, and the nodes under them.
  std::vector<uint8_t>& fixed = scratch.fixedParticle;
  fixed.assign(n, 0);
  for (uint32_t i = 0; i < n; ++i) fixed[i] = !(ps.inverseMass(begin + i) > 0);
  for (const BoxContact& c : boxContacts)
    if (inSheet(c.particle)) fixed[c.particle - begin] = 1;
  for (const SelfContact& c : selfContacts)
    for (uint32_t i : c.particles)
      if (inSheet(i)) fixed[i - begin] = 1;
  std::vector<int32_t>& freeNode = scratch.freeNode;
  freeNode.assign(grid.nodes, 0);
  for (uint32_t i = 0; i < n; ++i)
    if (fixed[i])
      for (int c = 0; c < 4; ++c)
        if (grid.weight[i][c] > 0) freeNode[grid.node[i][c]] = -1;
  int32_t unknowns = 0;
  for (int32_t& k : freeNode)
    if (k == 0) k = unknowns++;
  if (unknowns == 0) return;

  // The normal equations over the free nodes, their lower triangle: (P^T M P + kappa P^T J^T J P) X
  // = -kappa P^T J^T C. P's rows are the particles' bilinear weights.
  Eigen::MatrixXd& a = scratch.matrix;
  Eigen::VectorXd& b = scratch.rhs;
  a.setZero(3 * unknowns, 3 * unknowns);
  b.setZero(3 * unknowns);
  for (uint32_t i = 0; i < n; ++i) {
    if (fixed[i]) continue;
    const double m = 1.0 / double(ps.inverseMass(begin + i));
    for (int c = 0; c < 4; ++c)
      for (int d = 0; d < 4; ++d) {
        const int32_t p = freeNode[grid.node[i][c]], q = freeNode[grid.node[i][d]];
        if (p < q || q < 0) continue;
        const double w = m * double(grid.weight[i][c]) * double(grid.weight[i][d]);
        for (int k = 0; k < 3; ++k) a(3 * p + k, 3 * q + k) += w;
      }
  }
  const double kappa = grid.kappa;
  for (const uint32_t e : grid.edges) {
    const auto [i, j] = es.particles[e];
    const Vec3d d = (ps.p(i) - ps.p(j)).cast<double>();
    const double length = d.norm();
    if (!(length > 0)) continue;
    const Vec3d normal = d / length;
    const double error = length - double(es.restLength[e]);
    // g = phi(rest_i) - phi(rest_j) over the free nodes: at most eight.
    int32_t id[8];
    double g[8];
    int count = 0;
    const auto add = [&](uint32_t particle, double sign) {
      for (int c = 0; c < 4; ++c) {
        const int32_t k = freeNode[grid.node[particle - begin][c]];
        const double w = sign * double(grid.weight[particle - begin][c]);
        if (k < 0 || w == 0) continue;
        int at = 0;
        while (at < count && id[at] != k) ++at;
        if (at == count) id[count] = k, g[count++] = 0;
        g[at] += w;
      }
    };
    add(i, 1);
    add(j, -1);
    const Eigen::Matrix3d nn = kappa * normal * normal.transpose();
    for (int p = 0; p < count; ++p) {
      b.segment<3>(3 * id[p]) -= (kappa * g[p] * error) * normal;
      for (int q = 0; q < count; ++q)
        if (id[p] >= id[q]) a.block<3, 3>(3 * id[p], 3 * id[q]) += (g[p] * g[q]) * nn;
    }
  }
  scratch.llt.compute(a);  // reads the lower triangle
  if (scratch.llt.info() != Eigen::Success) return;
  Eigen::VectorXd x = scratch.llt.solve(b);
  // The step moves no particle more than grid.maxStep: beyond it the contacts found at the
  // substep's start may not see where it goes. Each particle's step is a convex combination of
  // the nodes', so scaling the nodes' bounds them all.
  double largest = 0;
  for (int32_t k = 0; k < unknowns; ++k) largest = std::max(largest, x.segment<3>(3 * k).norm());
  if (!std::isfinite(largest)) return;
  if (largest > grid.maxStep) x *= grid.maxStep / largest;
  for (uint32_t i = 0; i < n; ++i) {
    if (fixed[i]) continue;
    Vec3d dx = Vec3d::Zero();
    for (int c = 0; c < 4; ++c)
      if (const int32_t k = freeNode[grid.node[i][c]]; k >= 0) dx += double(grid.weight[i][c]) * x.segment<3>(3 * k);
    ps.p(begin + i) += dx.cast<float>();
  }
}

}  // namespace crease
