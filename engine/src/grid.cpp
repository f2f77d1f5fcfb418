#include "crease/grid.hpp"

#include <cmath>
#include <string>

namespace crease {

uint64_t gridParticleCount(const GridDesc& d) {
  if (d.resolutionX < 2 || d.resolutionZ < 2) return 0;
  const uint64_t nx = uint64_t(d.resolutionX), nz = uint64_t(d.resolutionZ);
  if (d.pattern != GridPattern::kEquilateral) return nx * nz;
  return nx * ((nz + 1) / 2) + (nx + 1) * (nz / 2);
}

Status makeGrid(const GridDesc& d, GridMesh* out) {
  auto bad = [](std::string m) { return Status::error(StatusCode::kInvalidArgument, std::move(m)); };
  if (!(std::isfinite(d.sizeX) && std::isfinite(d.sizeZ)) || d.sizeX <= 0 || d.sizeZ <= 0)
    return bad("grid size must be positive and finite");
  if (d.resolutionX < 2 || d.resolutionZ < 2) return bad("grid resolution must be at least 2 along x and z");
  if (!(std::isfinite(d.origin.x) && std::isfinite(d.origin.y) && std::isfinite(d.origin.z)))
    return bad("grid origin must be finite");
  if (!std::isfinite(d.dome)) return bad("grid dome must be finite");

  GridMesh m;
  const int nx = d.resolutionX, nz = d.resolutionZ;
  const float dx = d.sizeX / float(nx - 1), dz = d.sizeZ / float(nz - 1);
  m.positions.reserve(gridParticleCount(d));
  m.triangles.reserve(2 * size_t(nx) * size_t(nz));
  std::vector<std::vector<float>> rowX(nz);
  const double pi = 3.14159265358979323846;
  for (int j = 0; j < nz; ++j) {
    auto& xs = rowX[j];
    if (d.pattern == GridPattern::kEquilateral && j % 2 == 1) {
      xs.push_back(0.0f);
      for (int i = 0; i < nx - 1; ++i) xs.push_back((float(i) + 0.5f) * dx);
      xs.push_back(d.sizeX);
    } else {
      for (int i = 0; i < nx; ++i) xs.push_back(i == nx - 1 ? d.sizeX : float(i) * dx);
    }
    m.rowStart.push_back(uint32_t(m.positions.size()));
    const float z = j == nz - 1 ? d.sizeZ : float(j) * dz;
    const double across = std::cos(pi * (double(z) / d.sizeZ - 0.5));
    for (float x : xs) {  // no dome adds +-0, which leaves the height as it is
      const double height = d.dome * across * std::cos(pi * (double(x) / d.sizeX - 0.5));
      m.positions.push_back({d.origin.x + x, float(d.origin.y + height), d.origin.z + z});
    }
  }
  m.rowStart.push_back(uint32_t(m.positions.size()));

  // Triangles are wound so their normals point along +y.
  for (int j = 0; j + 1 < nz; ++j) {
    const uint32_t b0 = m.rowStart[j], t0 = m.rowStart[j + 1];
    if (d.pattern == GridPattern::kEquilateral) {
      // Zip the two rows together, always advancing the row whose next particle is nearer in x.
      const auto& xb = rowX[j];
      const auto& xt = rowX[j + 1];
      size_t i = 0, k = 0;
      while (i + 1 < xb.size() || k + 1 < xt.size()) {
        const bool advanceBottom = k + 1 == xt.size() || (i + 1 < xb.size() && xb[i + 1] < xt[k + 1]);
        if (advanceBottom) {
          m.triangles.push_back({b0 + uint32_t(i), t0 + uint32_t(k), b0 + uint32_t(i + 1)});
          ++i;
        } else {
          m.triangles.push_back({b0 + uint32_t(i), t0 + uint32_t(k), t0 + uint32_t(k + 1)});
          ++k;
        }
      }
      continue;
    }
    for (int i = 0; i + 1 < nx; ++i) {
      const uint32_t a = b0 + uint32_t(i), b = a + 1, dd = t0 + uint32_t(i), c = dd + 1;
      const bool flip = d.pattern == GridPattern::kAlternating && (i + j) % 2 == 1;
      if (!flip) {  // diagonal a-c
        m.triangles.push_back({a, c, b});
        m.triangles.push_back({a, dd, c});
      } else {  // diagonal b-d
        m.triangles.push_back({a, dd, b});
        m.triangles.push_back({b, dd, c});
      }
    }
  }
  *out = std::move(m);
  return Status::success();
}

}  // namespace crease
