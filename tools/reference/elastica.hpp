#pragma once
// Reference: the large-deflection cantilever under its own weight (the elastica), solved
// independently of the simulator. A clamped strip of length L, bending stiffness B (per
// unit width) and weight q per unit length, with theta(s) the angle below horizontal:
//   B theta'' = -q (L - s) cos(theta),   theta(0) = 0,   theta'(L) = 0.
// In u = s / L with alpha = q L^3 / B:  theta'' = -alpha (1 - u) cos(theta). Shooting on the
// clamp curvature theta'(0) (bisection; theta'(1) falls as it rises) with classical RK4,
// then the tip drop is L * integral of sin(theta) du.
// Source: e.g. Bisshopp and Drucker (1945), "Large deflection of cantilever beams"; the
// values 0.12347 (alpha 1), 0.33965 (3), 0.49591 (5), 0.70020 (10) are tested.
#include <cmath>

namespace crease::reference {

struct ElasticaEnd {
  double endCurvature;  // theta'(1)
  double tipDrop;       // integral of sin(theta) du, in units of L
};

inline ElasticaEnd integrateElastica(double alpha, double clampCurvature, int steps = 4000) {
  // State (theta, theta', drop); RK4 in u.
  double th = 0, dth = clampCurvature, drop = 0;
  const double h = 1.0 / steps;
  auto f = [alpha](double u, double t, double dt, double& a, double& b, double& c) {
    a = dt;
    b = -alpha * (1 - u) * std::cos(t);
    c = std::sin(t);
  };
  for (int i = 0; i < steps; ++i) {
    const double u = i * h;
    double k1[3], k2[3], k3[3], k4[3];
    f(u, th, dth, k1[0], k1[1], k1[2]);
    f(u + h / 2, th + h / 2 * k1[0], dth + h / 2 * k1[1], k2[0], k2[1], k2[2]);
    f(u + h / 2, th + h / 2 * k2[0], dth + h / 2 * k2[1], k3[0], k3[1], k3[2]);
    f(u + h, th + h * k3[0], dth + h * k3[1], k4[0], k4[1], k4[2]);
    th += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
    dth += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
    drop += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
  }
  return {dth, drop};
}

// Tip drop / L of the elastica for alpha = q L^3 / B.
inline double elasticaTipDrop(double alpha) {
  double lo = 0, hi = alpha;  // theta'(0) lies in [0, alpha]: the small-deflection value is alpha / 2
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (integrateElastica(alpha, mid).endCurvature > 0 ? hi : lo) = mid;
  }
  return integrateElastica(alpha, 0.5 * (lo + hi)).tipDrop;
}

}  // namespace crease::reference
