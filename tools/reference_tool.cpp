// The references of the accuracy sweep (DESIGN 4), computed independently of the solver:
//   build/bin/crease_reference elastica ALPHA   tip drop / L of the cantilever, alpha = q L^3 / B
//   build/bin/crease_reference anisotropy       CSV: energy of a sheet rolled onto a cylinder
//                                               (R = 0.1 m) against bend direction, over B/2 A/R^2
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "tools/reference/cylinder.hpp"
#include "tools/reference/elastica.hpp"

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "elastica") == 0) {
    char* end = nullptr;
    const double alpha = std::strtod(argv[2], &end);
    if (*end != '\0' || !(alpha > 0) || !std::isfinite(alpha)) {
      std::fprintf(stderr, "crease_reference: ALPHA must be a positive number, not '%s'\n", argv[2]);
      return 2;
    }
    std::printf("%.6f\n", crease::reference::elasticaTipDrop(alpha));
    return 0;
  }
  if (argc == 2 && std::strcmp(argv[1], "anisotropy") == 0) {
    using crease::GridPattern;
    std::printf("pattern,angle_deg,energy_ratio\n");
    const std::pair<GridPattern, const char*> patterns[] = {
        {GridPattern::kRegular, "regular"}, {GridPattern::kAlternating, "alternating"}, {GridPattern::kEquilateral, "equilateral"}};
    for (const auto& [pattern, name] : patterns)
      for (int k = 0; k <= 36; ++k) {
        const double degrees = 5.0 * k;
        std::printf("%s,%.1f,%.6f\n", name, degrees,
                    crease::reference::rolledEnergyRatio(pattern, 0.1, degrees * std::acos(-1.0) / 180.0));
      }
    return 0;
  }
  std::fprintf(stderr, "usage: crease_reference elastica ALPHA | crease_reference anisotropy\n");
  return 2;
}
