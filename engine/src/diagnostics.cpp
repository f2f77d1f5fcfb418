#include "engine/src/diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "engine/src/world_state.hpp"
#include "systems/bending_kernel.hpp"

namespace crease {

SheetMeasures measureSheet(const WorldState& w, const SheetRecord& sheet) {
  SheetMeasures m;
  m.asleep = w.sleep[&sheet - w.sheets.data()].asleep != 0;
  m.refinements = int64_t(sheet.splitLog.size());
  const ParticleStore& ps = w.particles;
  const uint32_t begin = sheet.particleBegin, end = sheet.particleBegin + sheet.particleCount;
  auto mine = [&](uint32_t i) { return i >= begin && i < end; };
  double mass = 0;
  Vec3d centre = Vec3d::Zero(), momentum = Vec3d::Zero(), moment = Vec3d::Zero();
  for (uint32_t i = begin; i < end; ++i) {
    if (ps.inverseMass(i) <= 0) continue;
    const double mi = 1.0 / double(ps.inverseMass(i));
    const Vec3d x = ps.position[i].cast<double>(), v = ps.velocity[i].cast<double>();
    mass += mi;
    centre += mi * x;
    momentum += mi * v;
    moment += mi * x.cross(v);
  }
  if (mass > 0) {  // L about the centre of mass = sum m x x v - c x P
    const Vec3d l = moment - (centre / mass).cross(momentum);
    m.angularMomentum = {float(l.x()), float(l.y()), float(l.z())};
    m.momentum = {float(momentum.x()), float(momentum.y()), float(momentum.z())};
  }
  for (uint32_t i = begin; i < end; ++i) {
    if (!ps.position[i].allFinite() || !ps.velocity[i].allFinite()) m.finite = false;
    m.maxDrop = std::max(m.maxDrop, double(ps.rest[i].y()) - double(ps.position[i].y()));
    const double speed2 = ps.velocity[i].cast<double>().squaredNorm();
    m.maxSpeed = std::max(m.maxSpeed, std::sqrt(speed2));
    if (ps.inverseMass(i) > 0) {
      m.kineticEnergy += 0.5 * speed2 / double(ps.inverseMass(i));
      m.potentialEnergy -= ps.position[i].cast<double>().dot(w.gravity.cast<double>()) / double(ps.inverseMass(i));
      for (const BoxState& box : w.boxes) {
        const Vec3f below = ps.position[i] - box.min, above = box.max - ps.position[i];
        m.penetration = std::max(m.penetration, double(std::min(below.minCoeff(), above.minCoeff())));
      }
      for (size_t c = 0; c < w.colliders.size(); ++c) {
        const Vec3f local = ps.position[i] - w.colliders[c].translation;
        const float depth = colliderDepth(w.colliderRecords[c].geometry, local, sheet.meanEdgeLength);
        m.penetration = std::max(m.penetration, double(depth));
      }
    }
  }
  const auto callerIndex = [&](uint32_t i) { return sheet.originalOf.empty() ? i - begin : sheet.originalOf[i - begin]; };
  double sumSquares = 0, stretchEnergy = 0;
  size_t edges = 0;
  for (size_t e = 0; e < w.edges.size(); ++e) {
    const auto [a, b] = w.edges.particles[e];
    if (!mine(a)) continue;
    const double len = (ps.position[a].cast<double>() - ps.position[b].cast<double>()).norm();
    const double strain = len / double(w.edges.restLength[e]) - 1.0;
    if (std::abs(strain) > m.maxEdgeStrain) {
      m.maxEdgeStrain = std::abs(strain);
      m.mostStrainedEdgeStrain = strain;
      m.mostStrainedEdge = {callerIndex(a), callerIndex(b)};
    }
    sumSquares += strain * strain;
    if (w.solver.method != SolverMethod::kPbd && w.edges.compliant() && w.edges.compliance[e] > 0)  // PBD: rigid
      stretchEnergy += 0.5 * std::pow(len - double(w.edges.restLength[e]), 2) / double(w.edges.compliance[e]);
    ++edges;
  }
  m.rmsEdgeStrain = edges ? std::sqrt(sumSquares / double(edges)) : 0.0;
  for (size_t s = 0; s < w.stencils.size(); ++s) {
    const auto [i0, i1, i2, i3] = w.stencils.particles[s];
    if (!mine(i0)) continue;
    const auto& k = w.stencils.K[s];
    const Vec3d x0 = ps.position[i0].cast<double>(), x1 = ps.position[i1].cast<double>();
    const Vec3d x2 = ps.position[i2].cast<double>(), x3 = ps.position[i3].cast<double>();
    Vec3d c = bendingVector<double>({double(k[0]), double(k[1]), double(k[2]), double(k[3])}, x0, x1, x2, x3);
    if (w.stencils.hasRestState()) {
      const Vec3d rp = w.stencils.restVector[s].cast<double>();
      if (rp.squaredNorm() > 0) {
        const BisectorFrame<double> f = bisectorFrame<double>(
            x0, x1, x2, x3, double(w.stencils.plasticCurvature[s]) * double(w.stencils.hingeHeight[s]));
        c -= rp.x() * f.t + rp.y() * f.m + rp.z() * f.b;
      }
      m.maxPlasticCurvature = std::max(m.maxPlasticCurvature, double(std::abs(w.stencils.plasticCurvature[s] - w.stencils.restCurvature[s])));
      m.maxDamage = std::max(m.maxDamage, double(w.stencils.damage[s]));
      m.plasticStencils += w.stencils.plasticCurvature[s] != w.stencils.restCurvature[s];
    }
    // k_b E = |C|^2 / (2 alpha_b) with C = v - F r_p (its normal part where the sheet bends
    // along its normals only; asked of the sheet, as the stencils' flags wait for the bake).
    if (sheet.bendsAlongNormal(w.solver.method)) {
      Vec3d n = Vec3d::Zero();
      c = bisectorNormal<double>(x0.data(), x1.data(), x2.data(), x3.data(), n.data()) ? Vec3d(c.dot(n) / n.squaredNorm() * n)
                                                                                   : Vec3d::Zero();
    }
    m.bendingEnergy += c.squaredNorm() / (2.0 * double(w.stencils.compliance[s]));
  }
  m.totalEnergy = m.kineticEnergy + m.potentialEnergy + m.bendingEnergy + stretchEnergy;
  return m;
}

double probeFoldAngleDeg(const ParticleStore& ps, const SheetRecord& sheet, std::array<float, 4> line) {
  const double x0 = line[0], z0 = line[1], dx = double(line[2]) - x0, dz = double(line[3]) - z0;
  Vec3d sum[2] = {Vec3d::Zero(), Vec3d::Zero()};
  bool seen[2] = {false, false};
  for (const auto& t : sheet.triangles) {
    const uint32_t a = sheet.particleBegin + t[0], b = sheet.particleBegin + t[1], c = sheet.particleBegin + t[2];
    const Vec3d centroid = (ps.rest[a] + ps.rest[b] + ps.rest[c]).cast<double>() / 3.0;
    const double side = dx * (centroid.z() - z0) - dz * (centroid.x() - x0);
    if (side == 0) continue;
    const int k = side > 0 ? 1 : 0;
    const Vec3d pa = ps.position[a].cast<double>();
    sum[k] += (ps.position[b].cast<double>() - pa).cross(ps.position[c].cast<double>() - pa);  // 2 A n
    seen[k] = true;
  }
  if (!seen[0] || !seen[1]) return std::nan("");
  const double denom = sum[0].norm() * sum[1].norm();
  if (denom == 0) return std::nan("");
  const double cosine = std::clamp(sum[0].dot(sum[1]) / denom, -1.0, 1.0);
  return std::acos(cosine) * 180.0 / std::numbers::pi;
}

double probeCreaseOffset(const WorldState& w, uint32_t sheet, std::array<float, 4> line) {
  const StencilStore& ss = w.stencils;
  const double x0 = line[0], z0 = line[1], dx = double(line[2]) - x0, dz = double(line[3]) - z0;
  const double length = std::hypot(dx, dz);
  if (!ss.hasRestState() || !(length > 0)) return std::nan("");
  double weighted = 0, weights = 0;
  for (size_t s = 0; s < ss.size(); ++s) {
    if (ss.sheet[s] != sheet || ss.plasticCurvature[s] == ss.restCurvature[s]) continue;  // not yielded
    const Vec3d a = w.particles.rest[ss.particles[s][0]].cast<double>(), b = w.particles.rest[ss.particles[s][1]].cast<double>();
    const Vec3d mid = 0.5 * (a + b);
    const double distance = (dx * (mid.z() - z0) - dz * (mid.x() - x0)) / length;
    const double weight = std::abs(double(ss.plasticCurvature[s])) * (b - a).norm();
    weighted += weight * distance * distance, weights += weight;
  }
  return weights > 0 ? std::sqrt(weighted / weights) : std::nan("");
}

uint64_t hashPositions(const ParticleStore& ps) {
  uint64_t h = 1469598103934665603ull;
  for (const Vec3f& p : ps.position)
    for (int c = 0; c < 3; ++c) {
      uint32_t bits;
      std::memcpy(&bits, &p[c], sizeof bits);
      for (int k = 0; k < 4; ++k) {
        h ^= (bits >> (8 * k)) & 0xffu;
        h *= 1099511628211ull;
      }
    }
  return h;
}

}  // namespace crease
