#include "systems/tether_system.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <queue>
#include <tuple>

namespace crease {

namespace {

using Vec3d = Eigen::Vector3d;

Vec3d restOf(const ParticleStore& ps, uint32_t i) { return ps.rest[i].cast<double>(); }

// Every triangle's edges as (lower end, upper end, opposite vertex, 1 if the triangle runs
// lower to upper), sorted: an edge's one or two triangles are neighbours in the list.
std::vector<std::array<uint32_t, 4>> sortedHalfEdges(const TetherSheet& sheet) {
  std::vector<std::array<uint32_t, 4>> out;
  for (const auto& t : sheet.triangles)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = t[k], b = t[(k + 1) % 3];
      out.push_back({std::min(a, b), std::max(a, b), t[(k + 2) % 3], a < b});
    }
  std::sort(out.begin(), out.end());
  return out;
}

// Is the rest sheet flat with a convex outline, so straight lines are distances along it?
bool flatAndConvex(const ParticleStore& ps, const TetherSheet& sheet,
                   const std::vector<std::array<uint32_t, 4>>& halfEdges) {
  if (sheet.triangles.empty()) return false;
  const auto x = [&](uint32_t local) { return restOf(ps, sheet.begin + local); };
  const auto& t0 = sheet.triangles[0];
  const Vec3d normal = (x(t0[1]) - x(t0[0])).cross(x(t0[2]) - x(t0[0])).normalized();
  double extent = 0;
  for (uint32_t i = 0; i < sheet.end - sheet.begin; ++i) extent = std::max(extent, (x(i) - x(t0[0])).norm());
  const double tolerance = 1e-6 * extent;
  for (uint32_t i = 0; i < sheet.end - sheet.begin; ++i)
    if (std::abs(normal.dot(x(i) - x(t0[0]))) > tolerance) return false;
  // Boundary edges (used by one triangle), directed as their triangle runs.
  std::vector<std::array<uint32_t, 2>> boundary;
  std::vector<uint32_t> boundaryVertices;
  for (size_t k = 0; k < halfEdges.size();) {
    size_t next = k;
    while (next < halfEdges.size() && halfEdges[next][0] == halfEdges[k][0] && halfEdges[next][1] == halfEdges[k][1]) ++next;
    if (next - k == 1) {
      const auto& e = halfEdges[k];
      boundary.push_back(e[3] ? std::array{e[0], e[1]} : std::array{e[1], e[0]});
      boundaryVertices.push_back(e[0]);
      boundaryVertices.push_back(e[1]);
    }
    k = next;
  }
  std::sort(boundaryVertices.begin(), boundaryVertices.end());
  boundaryVertices.erase(std::unique(boundaryVertices.begin(), boundaryVertices.end()), boundaryVertices.end());
  // Inside lies to the left of every boundary edge (seen along the normal): a hole's edges,
  // a notch or a second piece put some boundary vertex to the right of one.
  for (const auto& [a, b] : boundary) {
    const Vec3d inward = normal.cross(x(b) - x(a)).normalized();
    for (uint32_t v : boundaryVertices)
      if (inward.dot(x(v) - x(a)) < -tolerance) return false;
  }
  return true;
}

}  // namespace

void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned, std::span<const TetherSheet> sheets,
                  TetherStore& out) {
  constexpr size_t kMaxAnchors = 256;
  out.clear();
  for (const TetherSheet& sheet : sheets) {
    const uint32_t n = sheet.end - sheet.begin;
    // Connected pieces (union-find with path halving; the smaller index becomes the root).
    std::vector<uint32_t> piece(n);
    for (uint32_t i = 0; i < n; ++i) piece[i] = i;
    const auto root = [&](uint32_t i) {
      while (piece[i] != i) i = piece[i] = piece[piece[i]];
      return i;
    };
    for (const auto& t : sheet.triangles)
      for (int k = 0; k < 2; ++k) {
        const uint32_t ra = root(t[k]), rb = root(t[k + 1]);
        if (ra != rb) piece[std::max(ra, rb)] = std::min(ra, rb);
      }
    std::vector<std::pair<uint32_t, uint32_t>> pins;  // (piece, pin), sorted
    for (uint32_t i = 0; i < n; ++i)
      if (pinned[sheet.begin + i]) pins.push_back({root(i), i});
    if (pins.empty()) continue;
    std::sort(pins.begin(), pins.end());
    // Structure alone decides (a particle a handle drives now is tethered too; the solve
    // skips it while its mass is zero), so a rebake never changes the tethers.
    const auto emit = [&](uint32_t i, std::pair<float, uint32_t> first, std::pair<float, uint32_t> second) {
      out.particle.push_back(sheet.begin + i);
      out.anchor.push_back({sheet.begin + first.second, sheet.begin + second.second});
      out.length.push_back({first.first, second.first});
    };

    const std::vector<std::array<uint32_t, 4>> halfEdges = sortedHalfEdges(sheet);
    if (flatAndConvex(ps, sheet, halfEdges)) {
      std::vector<std::pair<uint32_t, uint32_t>> anchors;  // each piece's pins, sampled
      for (size_t first = 0; first < pins.size();) {
        size_t last = first;
        while (last < pins.size() && pins[last].first == pins[first].first) ++last;
        const size_t stride = (last - first + kMaxAnchors - 1) / kMaxAnchors;
        for (size_t k = first; k < last; k += stride) anchors.push_back(pins[k]);
        first = last;
      }
      std::vector<std::pair<float, uint32_t>> nearest;
      for (uint32_t i = 0; i < n; ++i) {
        if (pinned[sheet.begin + i]) continue;
        nearest.clear();
        const uint32_t mine = root(i);
        for (auto a = std::lower_bound(anchors.begin(), anchors.end(), std::pair{mine, 0u});
             a != anchors.end() && a->first == mine; ++a)
          nearest.push_back({(ps.rest[sheet.begin + i] - ps.rest[sheet.begin + a->second]).norm(), a->second});
        if (nearest.empty()) continue;
        const size_t k = std::min(nearest.size(), size_t(2));
        std::partial_sort(nearest.begin(), nearest.begin() + k, nearest.end());
        emit(i, nearest[0], nearest[k - 1]);  // the first twice where the piece has one pin
      }
      continue;
    }

    // Paths along the sheet: edges, and hinge shortcuts between the wings of two triangles.
    const auto x = [&](uint32_t local) { return restOf(ps, sheet.begin + local); };
    std::vector<std::tuple<uint32_t, uint32_t, double>> links;
    for (const auto& t : sheet.triangles)
      for (int k = 0; k < 3; ++k) links.push_back({t[k], t[(k + 1) % 3], (x(t[k]) - x(t[(k + 1) % 3])).norm()});
    for (size_t k = 0; k + 1 < halfEdges.size(); ++k) {
      const auto& h0 = halfEdges[k];
      const auto& h1 = halfEdges[k + 1];
      if (h0[0] != h1[0] || h0[1] != h1[1]) continue;
      // Unfold: each wing as (along the hinge, distance from it), on opposite sides.
      const Vec3d a = x(h0[0]), axis = x(h0[1]) - a;
      const double length = axis.norm();
      if (!(length > 0)) continue;
      const Vec3d u = axis / length;
      const auto planar = [&](uint32_t w) {
        const Vec3d d = x(w) - a;
        const double along = d.dot(u);
        return std::pair{along, (d - along * u).norm()};
      };
      const auto [t0, d0] = planar(h0[2]);
      const auto [t1, d1] = planar(h1[2]);
      if (!(d0 + d1 > 0)) continue;
      const double cross = t0 + (t1 - t0) * d0 / (d0 + d1);  // where the line meets the hinge
      if (cross < 0 || cross > length) continue;               // it would leave the two triangles
      links.push_back({h0[2], h1[2], std::hypot(t1 - t0, d0 + d1)});
    }
    std::vector<uint32_t> start(n + 1, 0);
    for (const auto& [a, b, d] : links) ++start[a + 1], ++start[b + 1];
    for (uint32_t i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<std::pair<uint32_t, double>> adjacent(start[n]);
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto& [a, b, d] : links) adjacent[fill[a]++] = {b, d}, adjacent[fill[b]++] = {a, d};

    // Dijkstra from every pin at once, keeping each particle's two nearest distinct pins.
    using Entry = std::tuple<double, uint32_t, uint32_t>;  // (distance, particle, pin)
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
    std::vector<std::array<std::pair<float, uint32_t>, 2>> label(n);
    std::vector<uint8_t> labels(n, 0);
    for (const auto& [p, pin] : pins) queue.push({0.0, pin, pin});
    while (!queue.empty()) {
      const auto [d, i, pin] = queue.top();
      queue.pop();
      if (labels[i] == 2 || (labels[i] == 1 && label[i][0].second == pin)) continue;
      label[i][labels[i]++] = {float(d), pin};
      for (uint32_t k = start[i]; k < start[i + 1]; ++k)
        if (labels[adjacent[k].first] < 2) queue.push({d + adjacent[k].second, adjacent[k].first, pin});
    }
    for (uint32_t i = 0; i < n; ++i)
      if (!pinned[sheet.begin + i] && labels[i] > 0) emit(i, label[i][0], label[i][labels[i] - 1]);
  }
}

}  // namespace crease
