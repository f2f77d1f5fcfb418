#include "systems/tether_system.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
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

// The rest sheet's unit normal if it is flat (every particle within 1e-6 of its extent of one
// plane), else zero.
Vec3d flatNormal(const ParticleStore& ps, const TetherSheet& sheet) {
  if (sheet.triangles.empty()) return Vec3d::Zero();
  const auto x = [&](uint32_t local) { return restOf(ps, sheet.begin + local); };
  const auto& t0 = sheet.triangles[0];
  const Vec3d normal = (x(t0[1]) - x(t0[0])).cross(x(t0[2]) - x(t0[0])).normalized();
  if (!normal.allFinite()) return Vec3d::Zero();
  double extent = 0;
  for (uint32_t i = 0; i < sheet.end - sheet.begin; ++i) extent = std::max(extent, (x(i) - x(t0[0])).norm());
  for (uint32_t i = 0; i < sheet.end - sheet.begin; ++i)
    if (std::abs(normal.dot(x(i) - x(t0[0]))) > 1e-6 * extent) return Vec3d::Zero();
  return normal;
}

// Is the flat rest sheet's outline convex, so straight lines are distances along it?
bool convexOutline(const ParticleStore& ps, const TetherSheet& sheet, const Vec3d& normal,
                   const std::vector<std::array<uint32_t, 4>>& halfEdges) {
  const auto x = [&](uint32_t local) { return restOf(ps, sheet.begin + local); };
  double extent = 0;
  for (uint32_t i = 0; i < sheet.end - sheet.begin; ++i) extent = std::max(extent, (x(i) - x(0)).norm());
  const double tolerance = 1e-6 * extent;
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

// Line of sight on a flat rest sheet: does the straight segment between two particles stay
// on the sheet? It is walked triangle by triangle from one end; leaving through a boundary
// edge, or starting out of the sheet at a boundary vertex, means no. Coordinates are the two
// of the plane's three that the normal's largest component leaves (orientation is kept), in
// double. Where a line passes within rounding of a vertex, a wrong sign can only move it by
// that much, and a malformed mesh ends the walk with "no".
class SightLines {
 public:
  SightLines(const ParticleStore& ps, const TetherSheet& sheet, const Vec3d& normal)
      : triangles_(sheet.triangles.begin(), sheet.triangles.end()) {
    int drop = 0;
    for (int c = 1; c < 3; ++c)
      if (std::abs(normal[c]) > std::abs(normal[drop])) drop = c;
    const int u = (drop + 1) % 3, v = (drop + 2) % 3;
    const uint32_t n = sheet.end - sheet.begin;
    point_.resize(n);
    for (uint32_t i = 0; i < n; ++i) point_[i] = {double(ps.rest[sheet.begin + i][u]), double(ps.rest[sheet.begin + i][v])};
    // Wind every triangle counter-clockwise in these coordinates.
    for (auto& t : triangles_)
      if (orient(t[0], t[1], t[2]) < 0) std::swap(t[1], t[2]);
    // Triangles around each vertex, and the neighbour across each edge (edge k: t[k], t[k+1]).
    start_.assign(n + 1, 0);
    for (const auto& t : triangles_)
      for (uint32_t w : t) ++start_[w + 1];
    for (uint32_t i = 0; i < n; ++i) start_[i + 1] += start_[i];
    around_.resize(start_[n]);
    std::vector<uint32_t> fill(start_.begin(), start_.end() - 1);
    std::vector<std::array<uint32_t, 4>> edges;  // (low, high, triangle, k)
    for (uint32_t f = 0; f < triangles_.size(); ++f)
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t a = triangles_[f][k], b = triangles_[f][(k + 1) % 3];
        around_[fill[a]++] = f;
        edges.push_back({std::min(a, b), std::max(a, b), f, k});
      }
    std::sort(edges.begin(), edges.end());
    across_.assign(triangles_.size(), {kNone, kNone, kNone});
    for (size_t k = 0; k + 1 < edges.size(); ++k)
      if (edges[k][0] == edges[k + 1][0] && edges[k][1] == edges[k + 1][1]) {
        across_[edges[k][2]][edges[k][3]] = edges[k + 1][2];
        across_[edges[k + 1][2]][edges[k + 1][3]] = edges[k][2];
      }
  }

  bool visible(uint32_t from, uint32_t to) const {
    uint32_t at = from;
    // Each triangle is entered at most once per vertex the segment passes through; the bound
    // only guards against a malformed mesh.
    for (size_t budget = 4 * triangles_.size() + 8; budget > 0; --budget) {
      if (at == to) return true;
      for (uint32_t k = start_[at]; k < start_[at + 1]; ++k) {  // an edge of the sheet
        const auto& t = triangles_[around_[k]];
        if (t[0] == to || t[1] == to || t[2] == to) return true;
      }
      // Two particles in one place (the sides of a slit): no direction to walk in.
      if (point_[at] == point_[to]) return false;
      // The triangle around `at` whose corner holds the direction to `to`.
      uint32_t f = kNone, a = 0, b = 0;
      for (uint32_t k = start_[at]; k < start_[at + 1] && f == kNone; ++k) {
        const auto& t = triangles_[around_[k]];
        const int c = t[0] == at ? 0 : t[1] == at ? 1 : 2;
        const uint32_t p = t[(c + 1) % 3], q = t[(c + 2) % 3];
        if (orient(at, p, to) >= 0 && orient(at, to, q) >= 0) f = around_[k], a = p, b = q;
      }
      if (f == kNone) return false;  // the segment leaves the sheet at `at`
      if (orient(at, to, a) == 0) { at = a; continue; }  // along the edge to a: go on from a
      if (orient(at, to, b) == 0) { at = b; continue; }
      // Cross triangles through the edges the line separates: a to its right, b to its left.
      const uint32_t origin = at;
      for (;;) {
        const uint32_t next = across_[f][edgeIndex(f, a, b)];
        if (next == kNone || --budget == 0) return false;  // out through the boundary
        f = next;
        const auto& t = triangles_[f];
        const uint32_t c = t[0] != a && t[0] != b ? t[0] : t[1] != a && t[1] != b ? t[1] : t[2];
        if (c == to) return true;
        const double side = orient(origin, to, c);
        if (side == 0) { at = c; break; }  // through the vertex c: go on from there
        (side > 0 ? b : a) = c;
      }
    }
    return false;
  }

 private:
  static constexpr uint32_t kNone = uint32_t(-1);
  double orient(uint32_t o, uint32_t p, uint32_t q) const {
    const auto& O = point_[o];
    const auto& P = point_[p];
    const auto& Q = point_[q];
    return (P[0] - O[0]) * (Q[1] - O[1]) - (P[1] - O[1]) * (Q[0] - O[0]);
  }
  uint32_t edgeIndex(uint32_t f, uint32_t a, uint32_t b) const {
    const auto& t = triangles_[f];
    for (uint32_t k = 0; k < 3; ++k)
      if ((t[k] == a && t[(k + 1) % 3] == b) || (t[k] == b && t[(k + 1) % 3] == a)) return k;
    return 0;
  }
  std::vector<std::array<uint32_t, 3>> triangles_;
  std::vector<std::array<double, 2>> point_;
  std::vector<uint32_t> start_, around_;
  std::vector<std::array<uint32_t, 3>> across_;
};

}  // namespace

void buildTethers(const ParticleStore& ps, const std::vector<uint8_t>& pinned, std::span<const TetherSheet> sheets,
                  TetherStore& out) {
  constexpr size_t kMaxAnchors = 256;
  out.clear();
  struct CornerTie {  // sorted so that a corner's ties run nearest first, outwards
    uint32_t level, corner;
    float length;
    uint32_t particle;
    auto operator<=>(const CornerTie&) const = default;
  };
  std::vector<CornerTie> cornerTies;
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

    TetherShape& shape = *sheet.shape;
    if (!shape.analysed) {
      shape.halfEdges = sortedHalfEdges(sheet);
      shape.normal = flatNormal(ps, sheet);
      shape.flat = shape.normal != Vec3d::Zero();
      shape.convex = shape.flat && convexOutline(ps, sheet, shape.normal, shape.halfEdges);
      if (shape.convex) shape.halfEdges = {};  // straight lines need no paths
      shape.analysed = true;
    }
    const std::vector<std::array<uint32_t, 4>>& halfEdges = shape.halfEdges;
    const Vec3d& normal = shape.normal;
    const bool flat = shape.flat;
    if (shape.convex) {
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

    // Dijkstra from every pin at once, keeping each particle's two nearest distinct pins. On a
    // flat sheet a path also goes straight from the last corner it turned at (its pivot) to
    // the next particle wherever that line stays on the sheet (Lazy Theta*, Nash, Koenig and
    // Tovey 2010: the line is assumed clear when pushed and checked when popped, one walk per
    // particle and pin). Paths then turn mostly where the outline makes them: within 0.01% of
    // the geodesic on an L, up to about 5% longer around holes, where edges and hinges alone
    // leave up to 8.2%. Every path is still one along the sheet, so never shorter than it.
    std::optional<SightLines> sight;
    if (flat) sight.emplace(ps, sheet, normal);
    // (distance, particle, pin, pivot, distance at the pivot, 1 if the line from the pivot is
    // known to stay on the sheet)
    using Entry = std::tuple<double, uint32_t, uint32_t, uint32_t, double, uint8_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
    std::vector<std::array<std::pair<float, uint32_t>, 2>> label(n);
    std::vector<uint8_t> labels(n, 0);
    // i's level: 0 without a corner tie, else 1 + its corner's level. Set once, when i gets its
    // first label; the corner has one already (it may have reached it from another pin).
    std::vector<uint32_t> depth(n, 0);
    const auto labelled = [&](uint32_t i, uint32_t pin) {
      return labels[i] == 2 || (labels[i] == 1 && label[i][0].second == pin);
    };
    for (const auto& [p, pin] : pins) queue.push({0.0, pin, pin, pin, 0.0, 1});
    while (!queue.empty()) {
      const auto [d, i, pin, pivot, atPivot, clear] = queue.top();
      queue.pop();
      if (labelled(i, pin)) continue;
      if (sight && !clear && !sight->visible(pivot, i)) {
        // The line from the pivot leaves the sheet: come from the best labelled neighbour
        // instead, over the link between them (a path along the sheet already, so it is not
        // looked at again), with that neighbour as the pivot.
        Entry best{INFINITY, i, pin, i, 0.0, 1};
        for (uint32_t k = start[i]; k < start[i + 1]; ++k) {
          const uint32_t j = adjacent[k].first;
          for (uint8_t l = 0; l < labels[j]; ++l)
            if (label[j][l].second == pin && label[j][l].first + adjacent[k].second < std::get<0>(best))
              best = {label[j][l].first + adjacent[k].second, i, pin, j, label[j][l].first, 1};
        }
        if (std::get<0>(best) < INFINITY) queue.push(best);
        continue;
      }
      if (labels[i] == 0 && sight && !pinned[sheet.begin + pivot]) {
        // The way from the nearest pin reaches i straight from a free particle: its pivot, a
        // corner of the outline, a particle on the line through one, or, where the line of
        // sight grazes the outline, a neighbour (a tie as long as a link then). Tie i to it too.
        depth[i] = depth[pivot] + 1;
        cornerTies.push_back({depth[i], sheet.begin + pivot, float(d - atPivot), sheet.begin + i});
      }
      label[i][labels[i]++] = {float(d), pin};
      for (uint32_t k = start[i]; k < start[i + 1]; ++k) {
        const uint32_t j = adjacent[k].first;
        if (labelled(j, pin)) continue;
        if (sight)
          queue.push({atPivot + (x(j) - x(pivot)).norm(), j, pin, pivot, atPivot, 0});
        else
          queue.push({d + adjacent[k].second, j, pin, i, d, 1});
      }
    }
    for (uint32_t i = 0; i < n; ++i)
      if (!pinned[sheet.begin + i] && labels[i] > 0) emit(i, label[i][0], label[i][labels[i] - 1]);
  }
  // Corner ties after the pin ties, by level and then by corner (a corner's ties all have
  // the level after its own).
  out.pinTies = uint32_t(out.size());
  out.groupStart = {out.pinTies};
  out.levelStart.clear();
  std::sort(cornerTies.begin(), cornerTies.end());
  for (size_t k = 0; k < cornerTies.size(); ++k) {
    const CornerTie& c = cornerTies[k];
    if (k > 0 && c.corner != cornerTies[k - 1].corner) out.groupStart.push_back(uint32_t(out.size()));
    if (k == 0 || c.level != cornerTies[k - 1].level) out.levelStart.push_back(uint32_t(out.groupStart.size() - 1));
    out.particle.push_back(c.particle);
    out.anchor.push_back({c.corner, c.corner});
    out.length.push_back({c.length, c.length});
  }
  if (!cornerTies.empty()) out.groupStart.push_back(uint32_t(out.size()));
  out.levelStart.push_back(uint32_t(out.groupStart.size() - 1));
}

}  // namespace crease
