#pragma once
// XPBD distance constraint (Macklin, Mueller, Chentanez 2016, "XPBD").
//   C = |pa - pb| - L,  grad_a C = n = (pa - pb)/|pa - pb|,  grad_b C = -n
//   dlambda = -(C + alpha~ lambda) / (wa + wb + alpha~),  alpha~ = alpha / h^2
//   pa += wa n dlambda,  pb -= wb n dlambda
// Pure function of positions and inverse masses: knows nothing of storage. Written out
// component by component in a fixed order: the AVX2 sweep performs the same operations in
// the same order, so both give the same bits.
#include <cmath>

namespace crease {

// pa, pb point at three consecutive coordinates. Applies one projection in place and
// returns the lambda increment.
template <class T>
inline T projectDistance(T* pa, T* pb, T wa, T wb, T restLength, T alphaTilde, T lambda) {
  const T dx = pa[0] - pb[0], dy = pa[1] - pb[1], dz = pa[2] - pb[2];
  const T len = std::sqrt(dx * dx + dy * dy + dz * dz);
  const T denom = wa + wb + alphaTilde;
  if (!(len > T(1e-12)) || !(denom > T(0))) return T(0);
  const T dlambda = -((len - restLength) + alphaTilde * lambda) / denom;
  const T s = dlambda / len;
  const T sa = wa * s, sb = wb * s;
  // A particle with w = 0 is not written at all: pinned particles take no colour slot, so
  // two constraints of one colour, on two threads, may share one.
  if (wa != T(0)) pa[0] += sa * dx, pa[1] += sa * dy, pa[2] += sa * dz;
  if (wb != T(0)) pb[0] -= sb * dx, pb[1] -= sb * dy, pb[2] -= sb * dz;
  return dlambda;
}

}  // namespace crease
