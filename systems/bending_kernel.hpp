#pragma once
// Bergou's isometric (quadratic) bending model (Bergou et al. 2006), used as a linear vector
// constraint (DESIGN 1.3). Vertex order is the StencilStore sketch: hinge (x0, x1), opposite
// x2 and x3.
//   e0 = x1 - x0, e1 = x2 - x0, e2 = x3 - x0, e3 = x2 - x1, e4 = x3 - x1 (rest mesh)
//   K = (c03 + c04, c01 + c02, -c01 - c03, -c02 - c04),  c0j = cot angle(e0, ej)
//   v(x) = sum_i K_i x_i,   E(x) = 3 / (2 (A0 + A1)) |v|^2
//   Constraint C(x) = v(x) - r, compliance alpha = (A0 + A1) / B  (k_b = B / 3)
//   XPBD: dlambda = -(C + alpha~ lambda) / (sum_i w_i K_i^2 + alpha~),  x_i += w_i K_i dlambda
// All functions are pure: they see positions and weights, never storage.
#include <algorithm>
#include <array>
#include <cmath>

#include "ecs/vec.hpp"

namespace crease {

inline constexpr double kMinStencilAngleDeg = 1;

template <class T>
struct BendingRest {
  std::array<T, 4> K{};  // cotangent weights
  T areaSum = 0;         // A0 + A1, m^2
  T hingeLength = 0;     // |e0|, m
};

template <class T>
inline T cotangent(const Vec3T<T>& a, const Vec3T<T>& b) {
  // cot of the angle between a and b = (a . b) / |a x b|
  return a.dot(b) / a.cross(b).norm();
}

// A0 + A1: the areas of the stencil's two triangles (hinge x0 x1, wings x2 and x3).
template <class T>
inline T stencilAreaSum(const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2, const Vec3T<T>& x3) {
  const Vec3T<T> e0 = x1 - x0;
  return T(0.5) * (e0.cross(x2 - x0).norm() + e0.cross(x3 - x0).norm());
}

// Rest quantities of a stencil from its rest positions.
template <class T>
inline BendingRest<T> bendingRest(const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2, const Vec3T<T>& x3) {
  const Vec3T<T> e0 = x1 - x0, e1 = x2 - x0, e2 = x3 - x0, e3 = x2 - x1, e4 = x3 - x1;
  const T c01 = cotangent<T>(e0, e1), c02 = cotangent<T>(e0, e2);
  const T c03 = cotangent<T>(-e0, e3), c04 = cotangent<T>(-e0, e4);
  BendingRest<T> r;
  r.K = {c03 + c04, c01 + c02, -c01 - c03, -c02 - c04};
  // Sliver guard: an angle near 0 sends its cotangent, and the hinge's stiffness with it,
  // towards infinity. K is scaled down so no cotangent exceeds cot(kMinStencilAngle): its
  // direction, which is what makes v vanish on the flat rest stencil, is kept, and the
  // hinge bends softer than the model says (by the square of the factor).
  const T largest = std::max(std::max(std::abs(c01), std::abs(c02)), std::max(std::abs(c03), std::abs(c04)));
  const T limit = T(1) / std::tan(T(kMinStencilAngleDeg) * T(3.14159265358979323846) / T(180));
  if (largest > limit)
    for (T& k : r.K) k *= limit / largest;
  r.areaSum = stencilAreaSum<T>(x0, x1, x2, x3);
  r.hingeLength = e0.norm();
  return r;
}

// v(x) = sum_i K_i x_i (zero on a flat or rigidly moved flat stencil).
template <class T>
inline Vec3T<T> bendingVector(const std::array<T, 4>& K, const Vec3T<T>& x0, const Vec3T<T>& x1,
                              const Vec3T<T>& x2, const Vec3T<T>& x3) {
  return K[0] * x0 + K[1] * x1 + K[2] * x2 + K[3] * x3;
}

// Bergou's energy E(x) = 3 / (2 (A0 + A1)) |v|^2 (multiply by k_b = B/3 for joules).
template <class T>
inline T bendingEnergy(const BendingRest<T>& rest, const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2,
                       const Vec3T<T>& x3) {
  return T(3) / (T(2) * rest.areaSum) * bendingVector<T>(rest.K, x0, x1, x2, x3).squaredNorm();
}

// Signed dihedral angle of the stencil (0 flat, +-pi folded flat), robust at 0 and pi.
// n0 is the normal of triangle (x0, x1, x2), n1 of (x1, x0, x3); both agree on a flat stencil.
template <class T>
inline T dihedralAngle(const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2, const Vec3T<T>& x3) {
  const Vec3T<T> e0 = x1 - x0;
  const Vec3T<T> n0 = e0.cross(x2 - x0);
  const Vec3T<T> n1 = (x3 - x0).cross(e0);
  const T len = e0.norm();
  if (len <= T(0)) return T(0);
  const Vec3T<T> t = e0 / len;
  return std::atan2(n0.cross(n1).dot(t), n0.dot(n1));
}

// The stencil's bisector frame (DESIGN 1.3): hinge direction t, the bisector normal
// m = cos(theta/2) n0 + sin(theta/2) (t x n0) (triangle 0's unit normal turned half the
// signed dihedral angle toward triangle 1's), and b = t x m. Defined at theta = 0 and at
// +-pi, unchanged by rigid motion of the stencil. theta is unwrapped to lie within pi of
// `reference` (the hinge's rest angle): a fold pressed to flat and a hair beyond keeps its
// frame instead of flipping with atan2's branch cut.
template <class T>
struct BisectorFrame {
  Vec3T<T> t, m, b;
  T theta;  // signed dihedral angle, rad
};

template <class T>
inline BisectorFrame<T> bisectorFrame(const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2, const Vec3T<T>& x3,
                                      T reference = T(0)) {
  BisectorFrame<T> f;
  const Vec3T<T> e0 = x1 - x0;
  f.t = e0.normalized();
  const Vec3T<T> n0 = e0.cross(x2 - x0).normalized();
  const Vec3T<T> n1 = (x3 - x0).cross(e0).normalized();
  f.theta = std::atan2(n0.cross(n1).dot(f.t), n0.dot(n1));
  const T pi = T(3.14159265358979323846);
  if (f.theta - reference > pi) f.theta -= 2 * pi;
  if (f.theta - reference < -pi) f.theta += 2 * pi;
  f.m = std::cos(f.theta / 2) * n0 + std::sin(f.theta / 2) * f.t.cross(n0);
  f.b = f.t.cross(f.m);
  return f;
}

// Rest vector r_p of a stencil whose rest hinge is folded to the dihedral angle thetaP,
// in bisector-frame coordinates (r . t, r . m, r . b): v of the rest stencil with x3 turned
// about the hinge until the dihedral angle is thetaP. For an isometric hinge only the m
// component is non-zero: the correction it drives applies no torque.
template <class T>
inline Vec3T<T> foldedRestVector(const std::array<T, 4>& K, const Vec3T<T>& x0, const Vec3T<T>& x1, const Vec3T<T>& x2,
                                 const Vec3T<T>& x3, T thetaP) {
  const BisectorFrame<T> rest = bisectorFrame<T>(x0, x1, x2, x3);
  // Turning x3 about t by phi changes the dihedral angle by phi (n1 turns with x3).
  const Eigen::AngleAxis<T> turn(thetaP - rest.theta, rest.t);
  const Vec3T<T> y3 = x0 + turn * (x3 - x0);
  const BisectorFrame<T> f = bisectorFrame<T>(x0, x1, x2, y3);
  const Vec3T<T> v = bendingVector<T>(K, x0, x1, x2, y3);
  return {v.dot(f.t), v.dot(f.m), v.dot(f.b)};
}

// One XPBD projection of the vector constraint C = v(x) - r on positions x0..x3 (each
// pointing at three coordinates), in place. The gradient is constant (grad_i C = K_i I),
// so the denominator is the same scalar for all three components. lambda (three values)
// is updated in place. Written out in a fixed order, mirrored by the AVX2 sweep.
template <class T>
inline void projectBending(T* x0, T* x1, T* x2, T* x3, const T* K, const T* w, const T* restVector, T alphaTilde,
                           T* lambda) {
  const T denom = w[0] * (K[0] * K[0]) + w[1] * (K[1] * K[1]) + w[2] * (K[2] * K[2]) + w[3] * (K[3] * K[3]) + alphaTilde;
  if (!(denom > T(0))) return;
  const T a0 = w[0] * K[0], a1 = w[1] * K[1], a2 = w[2] * K[2], a3 = w[3] * K[3];
  for (int c = 0; c < 3; ++c) {
    const T v = K[0] * x0[c] + K[1] * x1[c] + K[2] * x2[c] + K[3] * x3[c] - restVector[c];
    const T dl = -(v + alphaTilde * lambda[c]) / denom;
    if (w[0] != T(0)) x0[c] += a0 * dl;  // w = 0: never written (see projectDistance)
    if (w[1] != T(0)) x1[c] += a1 * dl;
    if (w[2] != T(0)) x2[c] += a2 * dl;
    if (w[3] != T(0)) x3[c] += a3 * dl;
    lambda[c] += dl;
  }
}

// A vector d along the bisector normal of the stencil at x0..x3 (either sign, not unit), or
// false where a triangle has collapsed. With c0 = e0 x (x2 - x0) and c1 = (x3 - x0) x e0
// (lengths l0, l1): l1 c0 + l0 c1, parallel to n0 + n1, while the hinge is folded less
// than 90 degrees, else e0 x (l1 c0 - l0 c1), parallel to e0 x (n0 - n1), which stays
// defined when the stencil is folded flat (both are parallel to bisectorFrame's m). Written
// out in a fixed order, mirrored by the AVX2 sweep.
template <class T>
inline bool bisectorNormal(const T* x0, const T* x1, const T* x2, const T* x3, T d[3]) {
  const T e[3] = {x1[0] - x0[0], x1[1] - x0[1], x1[2] - x0[2]};
  const T u[3] = {x2[0] - x0[0], x2[1] - x0[1], x2[2] - x0[2]};
  const T q[3] = {x3[0] - x0[0], x3[1] - x0[1], x3[2] - x0[2]};
  const T c0[3] = {e[1] * u[2] - e[2] * u[1], e[2] * u[0] - e[0] * u[2], e[0] * u[1] - e[1] * u[0]};
  const T c1[3] = {q[1] * e[2] - q[2] * e[1], q[2] * e[0] - q[0] * e[2], q[0] * e[1] - q[1] * e[0]};
  const T s0 = c0[0] * c0[0] + c0[1] * c0[1] + c0[2] * c0[2];
  const T s1 = c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2];
  if (!(s0 > T(0)) || !(s1 > T(0))) return false;
  const T l0 = std::sqrt(s0), l1 = std::sqrt(s1);
  if (c0[0] * c1[0] + c0[1] * c1[1] + c0[2] * c1[2] >= T(0)) {
    for (int k = 0; k < 3; ++k) d[k] = l1 * c0[k] + l0 * c1[k];
  } else {
    const T g[3] = {l1 * c0[0] - l0 * c1[0], l1 * c0[1] - l0 * c1[1], l1 * c0[2] - l0 * c1[2]};
    d[0] = e[1] * g[2] - e[2] * g[1], d[1] = e[2] * g[0] - e[0] * g[2], d[2] = e[0] * g[1] - e[1] * g[0];
  }
  return d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > T(0);
}

// projectBending along the bisector normal m only: C_m = m . (v(x) - r), m from the positions
// before the projection, held fixed (grad_i C_m = K_i m: projectBending's denominator). The
// bending of sheets whose stretch is compliant: an in-plane deformation that is not affine
// gives v an in-plane part, which projectBending resists as a membrane stiffness the material
// does not have (on the rubbery swing it held 99% of the bending energy). With m = d / |d|:
// dx_i = w_i K_i dl d, dl = -(d . (v - r) + alpha~ d . lambda) / (denominator |d|^2), so m is
// never normalised, and its sign does not matter.
template <class T>
inline void projectBendingAlongNormal(T* x0, T* x1, T* x2, T* x3, const T* K, const T* w, const T* restVector,
                                      T alphaTilde, T* lambda) {
  const T denom = w[0] * (K[0] * K[0]) + w[1] * (K[1] * K[1]) + w[2] * (K[2] * K[2]) + w[3] * (K[3] * K[3]) + alphaTilde;
  T d[3];
  if (!(denom > T(0)) || !bisectorNormal<T>(x0, x1, x2, x3, d)) return;
  T c = 0, l = 0;
  for (int k = 0; k < 3; ++k) {
    c += d[k] * (K[0] * x0[k] + K[1] * x1[k] + K[2] * x2[k] + K[3] * x3[k] - restVector[k]);
    l += d[k] * lambda[k];
  }
  const T dl = -(c + alphaTilde * l) / (denom * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
  const T a0 = w[0] * K[0], a1 = w[1] * K[1], a2 = w[2] * K[2], a3 = w[3] * K[3];
  for (int k = 0; k < 3; ++k) {
    const T step = dl * d[k];
    if (w[0] != T(0)) x0[k] += a0 * step;
    if (w[1] != T(0)) x1[k] += a1 * step;
    if (w[2] != T(0)) x2[k] += a2 * step;
    if (w[3] != T(0)) x3[k] += a3 * step;
    lambda[k] += step;
  }
}

}  // namespace crease
