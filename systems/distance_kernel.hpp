#pragma once
// XPBD distance constraint (Macklin, Mueller, Chentanez 2016, "XPBD").
//   C = |pa - pb| - L,  grad_a C = n = (pa - pb)/|pa - pb|,  grad_b C = -n
//   dlambda = -(C + alpha~ lambda) / (wa + wb + alpha~),  alpha~ = alpha / h^2
//   pa += wa n dlambda,  pb -= wb n dlambda
// Pure function of positions and inverse masses: knows nothing of storage.
#include "ecs/vec.hpp"

namespace crease {

// Applies one projection in place; returns the lambda increment.
template <class T>
inline T projectDistance(Vec3T<T>& pa, Vec3T<T>& pb, T wa, T wb, T restLength, T alphaTilde, T lambda) {
  const Vec3T<T> d = pa - pb;
  const T len = d.norm();
  const T denom = wa + wb + alphaTilde;
  if (len <= T(1e-12) || denom <= T(0)) return T(0);
  const Vec3T<T> n = d / len;
  const T c = len - restLength;
  const T dlambda = -(c + alphaTilde * lambda) / denom;
  pa += (wa * dlambda) * n;
  pb -= (wb * dlambda) * n;
  return dlambda;
}

}  // namespace crease
