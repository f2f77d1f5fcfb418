// What a host reads out of a world besides positions: vertex buffers, snapshots, debug lines.
#include <cmath>
#include <cstring>
#include <optional>
#include <span>
#include <string>

#include "crease/world.hpp"
#include "engine/src/world_internal.hpp"

namespace crease {
namespace {

// FNV-1a, 64 bits.
uint64_t fnv(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t k = 0; k < n; ++k) h = (h ^ p[k]) * 1099511628211ull;
  return h;
}
template <class T>
uint64_t fnvArray(const std::vector<T>& v, uint64_t h) {
  const uint64_t n = v.size();
  return fnv(v.data(), v.size() * sizeof(T), fnv(&n, sizeof n, h));
}

}  // namespace

// What a snapshot must match: the arrays' sizes and the constraint order (fixed by the bake).
uint64_t structureHash(const WorldState& w) {
  uint64_t h = fnvArray(w.edges.particles, fnvArray(w.stencils.particles, fnvArray(w.pinned, 0)));
  const uint64_t counts[] = {w.particles.size(), w.stencils.restVector.size(), w.sheets.size(), w.boxes.size(),
                             w.handles.size(), w.colliders.size()};
  h = fnv(counts, sizeof counts, h);
  for (const HandleState& hs : w.handles) h = fnvArray(hs.particles, h);
  for (const ColliderRecord& r : w.colliderRecords) {  // what each collider is, not only how many
    const ColliderGeometry& g = r.geometry;
    const float shape[] = {float(g.kind), g.a.x(), g.a.y(), g.a.z(), g.b.x(), g.b.y(), g.b.z(), g.radius,
                           g.mesh ? float(g.mesh->triangles.size()) : 0.0f};
    h = fnv(shape, sizeof shape, h);
  }
  for (const SheetRecord& s : w.sheets) {
    const uint8_t sleeps = s.sleeps;
    h = fnv(&sleeps, 1, h);
  }
  return h;
}

namespace {

struct SnapshotHeader {
  char magic[4] = {'C', 'R', 'S', 'N'};
  uint32_t version = 5;  // 5: refinement's splits (4: the sheets' sleep, colliders, handles' anchors)
  uint64_t payloadSize = 0, structure = 0, payloadHash = 0;
  uint64_t preSplitStructure = 0;  // the structure before the world's first split (its own if none)
};

// The payload: each sheet's splits (sized: log, passes), the time, then forEachDynamicArray's.
std::vector<std::byte> serialize(WorldState& w) {
  if (w.needsBake) crease::bake(w);  // the constraint order a snapshot speaks of is the baked one
  std::vector<std::byte> out(sizeof(SnapshotHeader));
  auto append = [&](const void* p, size_t n) {
    const size_t at = out.size();
    out.resize(at + n);
    if (n) std::memcpy(out.data() + at, p, n);
  };
  const auto fixed = [&](const auto& v) { append(v.data(), v.size() * sizeof(v[0])); };
  const auto sized = [&](const auto& v) {
    const uint64_t n = v.size();
    append(&n, sizeof n);
    fixed(v);
  };
  for (const SheetRecord& s : w.sheets) sized(s.splitLog), sized(s.splitPasses);
  append(&w.time, sizeof w.time);
  forEachDynamicArray(w, fixed, sized);
  SnapshotHeader header;
  header.payloadSize = out.size() - sizeof header;
  header.structure = structureHash(w);
  header.preSplitStructure = w.preSplitStructure ? w.preSplitStructure : header.structure;
  header.payloadHash = fnv(out.data() + sizeof header, header.payloadSize);
  std::memcpy(out.data(), &header, sizeof header);
  return out;
}

// A colour per sweep range, cycling through a fixed palette; the serial sets (the overflow,
// the late set) are white.
uint32_t rangeColour(size_t range, const SweepRanges& r) {
  static constexpr uint32_t kPalette[] = {0xe6194bff, 0x3cb44bff, 0xffe119ff, 0x4363d8ff, 0xf58231ff, 0x911eb4ff,
                                          0x46f0f0ff, 0xf032e6ff, 0xbcf60cff, 0xfabebeff, 0x008080ff, 0xe6beffff};
  if (range >= r.overflowRange() || r.colours == 0) return 0xffffffffu;
  return kPalette[(range % size_t(r.colours)) % std::size(kPalette)];
}

}  // namespace

Status World::copyVertices(SheetId id, std::span<float> out, size_t stride, size_t positionOffset,
                           size_t normalOffset) const {
  const SheetRecord* s = findSheet(*state_, id);
  if (!s) return Status::error(StatusCode::kStaleId, "no such sheet");
  if (stride < 6 || positionOffset > stride - 3 || normalOffset > stride - 3)
    return invalid("vertex stride must hold 3 position and 3 normal floats at their offsets");
  const bool overlap = positionOffset < normalOffset + 3 && normalOffset < positionOffset + 3;
  if (overlap) return invalid("vertex position and normal offsets overlap");
  if (out.size() / stride < s->particleCount) return invalid("vertex buffer is smaller than particles x stride");
  const std::vector<Vec3f>& x = state_->particles.position;
  std::vector<Vec3f> normal(s->particleCount, Vec3f::Zero());
  for (const auto& t : s->triangles) {
    const Vec3f a = x[s->particleBegin + t[0]], b = x[s->particleBegin + t[1]], c = x[s->particleBegin + t[2]];
    const Vec3f n = (b - a).cross(c - a);  // twice the area times the unit normal: area weighted
    for (uint32_t v : t) normal[v] += n;
  }
  for (uint32_t k = 0; k < s->particleCount; ++k) {
    const uint32_t slot = s->slot(k);
    const Vec3f p = x[s->particleBegin + slot];
    const float length = normal[slot].norm();
    const Vec3f n = length > 0 ? Vec3f(normal[slot] / length) : Vec3f(0, 1, 0);
    float* v = out.data() + k * stride;
    for (int c = 0; c < 3; ++c) v[positionOffset + c] = p[c], v[normalOffset + c] = n[c];
  }
  return Status::success();
}

size_t World::snapshotSize() const {
  WorldState& w = *state_;
  if (w.needsBake) crease::bake(w);  // as serialize does (the size does not depend on the order)
  size_t n = sizeof(SnapshotHeader) + sizeof(w.time);
  const auto fixed = [&](const auto& v) { n += v.size() * sizeof(v[0]); };
  for (const SheetRecord& s : w.sheets) n += 2 * sizeof(uint64_t), fixed(s.splitLog), fixed(s.splitPasses);
  forEachDynamicArray(w, fixed, [&](const auto& v) { n += sizeof(uint64_t), fixed(v); });
  return n;
}

Status World::snapshot(std::span<std::byte> out) const {
  const std::vector<std::byte> bytes = serialize(*state_);
  if (out.size() < bytes.size())
    return invalid("snapshot buffer holds " + std::to_string(out.size()) + " bytes, " + std::to_string(bytes.size()) +
                   " needed (snapshotSize)");
  std::memcpy(out.data(), bytes.data(), bytes.size());
  return Status::success();
}

Status World::restore(std::span<const std::byte> in) {
  WorldState& w = *state_;
  SnapshotHeader header, expected;
  if (in.size() < sizeof header) return invalid("snapshot is truncated: shorter than its header");
  std::memcpy(&header, in.data(), sizeof header);
  if (std::memcmp(header.magic, expected.magic, 4) != 0) return invalid("not a Crease snapshot (bad magic)");
  if (header.version != expected.version)
    return invalid("snapshot version " + std::to_string(header.version) + " is not supported (this build reads " +
                   std::to_string(expected.version) + ")");
  if (header.payloadSize != in.size() - sizeof header) return invalid("snapshot is truncated or has trailing bytes");
  const std::byte* payload = in.data() + sizeof header;
  if (fnv(payload, header.payloadSize) != header.payloadHash) return invalid("snapshot is corrupted (checksum)");
  if (w.needsBake) crease::bake(w);
  size_t at = 0;
  bool ok = true;
  auto take = [&](void* p, size_t n) {
    ok = ok && n <= header.payloadSize - at;
    if (ok && n) std::memcpy(p, payload + at, n);
    at += ok ? n : 0;
  };
  const auto fixed = [&](auto&& v) { take(v.data(), v.size() * sizeof(v[0])); };
  const auto sized = [&](auto& v) {
    uint64_t n = 0;
    take(&n, sizeof n);
    ok = ok && n <= (header.payloadSize - at) / sizeof(v[0]);
    if (ok) v.resize(n), fixed(v);
  };
  // A refined world's snapshot restores into one built the same way that has made only some
  // of its splits (a fresh one, say): the rest are replayed, pass by pass, on a copy kept to
  // put back if anything after fails.
  struct Splits {
    std::vector<std::array<uint32_t, 2>> log;
    std::vector<uint32_t> passes;
  };
  std::vector<Splits> splits(w.sheets.size());
  for (Splits& s : splits) sized(s.log), sized(s.passes);
  struct Topology {
    ParticleStore particles;
    std::vector<uint8_t> pinned;
    EdgeStore edges;
    StencilStore stencils;
    std::vector<SheetRecord> sheets;
    SweepRanges stretchSweep, bendSweep;
    std::vector<HandleState> handles;
    uint8_t needsBake;
    uint64_t preSplitStructure;
  };
  std::optional<Topology> before;
  const auto fail = [&](const std::string& why) {
    if (before) {
      w.particles = std::move(before->particles), w.pinned = std::move(before->pinned), w.edges = std::move(before->edges);
      w.stencils = std::move(before->stencils), w.sheets = std::move(before->sheets);
      w.stretchSweep = std::move(before->stretchSweep), w.bendSweep = std::move(before->bendSweep);
      w.handles = std::move(before->handles), w.needsBake = before->needsBake;
      w.preSplitStructure = before->preSplitStructure;
      w.strainCap = {};
    }
    return invalid(why);
  };
  if (const uint64_t structure = structureHash(w); ok && header.structure != structure) {
    const uint64_t own = w.preSplitStructure ? w.preSplitStructure : structure;
    bool prefix = header.preSplitStructure == own && w.solver.global == GlobalSolve::kOff;
    for (size_t k = 0; k < splits.size() && prefix; ++k) {
      const SheetRecord& s = w.sheets[k];
      prefix = s.splitPasses.size() <= splits[k].passes.size() && s.splitLog.size() <= splits[k].log.size() &&
               std::equal(s.splitPasses.begin(), s.splitPasses.end(), splits[k].passes.begin()) &&
               std::equal(s.splitLog.begin(), s.splitLog.end(), splits[k].log.begin());
    }
    if (!prefix)
      return invalid("snapshot is of a different world (sheets, constraints, pins, boxes, colliders, handles or splits "
                     "differ; a refined world's snapshot restores into one with some of its splits, not more)");
    before = Topology{w.particles, w.pinned, w.edges, w.stencils, w.sheets, w.stretchSweep, w.bendSweep, w.handles,
                      w.needsBake, w.preSplitStructure};
    for (uint32_t k = 0; k < splits.size(); ++k) {
      size_t first = w.sheets[k].splitLog.size();
      for (size_t pass = w.sheets[k].splitPasses.size(); pass < splits[k].passes.size(); ++pass) {
        const size_t count = std::min<size_t>(splits[k].passes[pass], splits[k].log.size() - first);
        splitEdges(w, k, std::span(splits[k].log).subspan(first, count));
        first += count;
      }
    }
    if (structureHash(w) != header.structure) return fail("snapshot's splits do not replay onto this world");
  }

  // Read into a copy, then swap it in: a bad buffer leaves the world as it was.
  struct Copy {
    double time;
    ParticleStore particles;
    StencilStore stencils;
    std::vector<SheetSleep> sleep;
    std::vector<BoxState> boxes;
    std::vector<BoxRecord> boxRecords;
    std::vector<ColliderState> colliders;
    std::vector<ColliderRecord> colliderRecords;
    std::vector<HandleState> handles;
  } c{w.time, w.particles, {}, w.sleep, w.boxes, w.boxRecords, w.colliders, w.colliderRecords, w.handles};
  StencilStore::forEachField(
      [](Field kind, auto& copy, const auto& field) {
        if (kind == Field::kState) copy = field;
      },
      c.stencils, w.stencils);
  take(&c.time, sizeof c.time);
  forEachDynamicArray(c, fixed, sized);
  if (!ok || at != header.payloadSize) return fail("snapshot payload does not match its world");
  // A checksum is no guarantee: what would break the solver's assumptions is refused.
  for (size_t i = 0; i < c.particles.size(); ++i) {
    const bool finite = c.particles.predicted[i].allFinite() && c.particles.position[i].allFinite() &&
                        c.particles.velocity[i].allFinite() && c.particles.inverseMass(i) >= 0;
    if (!finite || (w.pinned[i] && c.particles.inverseMass(i) != 0))
      return fail("snapshot particle " + std::to_string(i) + " is not finite, or has mass where it is pinned");
  }
  for (const ColliderState& s : c.colliders)
    if (!s.translation.allFinite() || !s.displacement.allFinite() || !(s.friction >= 0) || !std::isfinite(s.friction))
      return fail("snapshot collider state is malformed");
  for (const SheetSleep& s : c.sleep)
    if (s.asleep > 1 || !(s.stillFor >= 0) || !std::isfinite(s.stillFor) || !s.lo.allFinite() || !s.hi.allFinite())
      return fail("snapshot sleep state is malformed");
  for (const HandleState& h : c.handles) {
    const bool anchored = std::all_of(h.anchor.begin(), h.anchor.end(), [](const Vec3f& a) { return a.allFinite(); });
    if (h.driving > 1 || !anchored) return fail("snapshot handle state is malformed");
  }
  for (const auto& keys : [&] {
         std::vector<const std::vector<KeyframeF>*> all;
         for (const BoxRecord& r : c.boxRecords) all.push_back(&r.keys);
         for (const ColliderRecord& r : c.colliderRecords) all.push_back(&r.keys);
         for (const HandleState& h : c.handles) all.push_back(&h.keys);
         return all;
       }())
    for (size_t k = 0; k < keys->size(); ++k)
      if (!std::isfinite((*keys)[k].time) || !(*keys)[k].offset.allFinite() || (k > 0 && (*keys)[k].time < (*keys)[k - 1].time))
        return fail("snapshot keyframes are malformed");
  w.time = c.time;
  w.particles = std::move(c.particles);
  StencilStore::forEachField(
      [](Field kind, auto& field, auto& copy) {
        if (kind == Field::kState) field.swap(copy);
      },
      w.stencils, c.stencils);
  w.sleep = std::move(c.sleep);
  w.boxes = std::move(c.boxes);
  w.boxRecords = std::move(c.boxRecords);
  w.colliders = std::move(c.colliders);
  w.colliderRecords = std::move(c.colliderRecords);
  w.handles = std::move(c.handles);
  w.contacts.clear();
  w.selfContacts.clear();
  std::fill(w.colliderTouch.begin(), w.colliderTouch.end(), ColliderTouch{});
  w.health = {};  // every restored value was checked finite
  return Status::success();
}

// A circle of radius r about centre c in the plane of unit vectors u and v, in 24 chords.
static void drawCircle(const DebugDraw& draw, const Vec3f& c, const Vec3f& u, const Vec3f& v, float r, uint32_t rgba) {
  constexpr int kChords = 24;
  for (int k = 0; k < kChords; ++k) {
    const float a0 = 2.0f * float(M_PI) * float(k) / kChords, a1 = 2.0f * float(M_PI) * float(k + 1) / kChords;
    draw.line(draw.context, toV(c + r * (std::cos(a0) * u + std::sin(a0) * v)),
              toV(c + r * (std::cos(a1) * u + std::sin(a1) * v)), rgba);
  }
}

static void drawCollider(const DebugDraw& draw, const ColliderGeometry& g, const Vec3f& at) {
  constexpr uint32_t kColour = 0xc08040ffu;
  // Two unit vectors across n.
  const auto across = [](const Vec3f& n) {
    const Vec3f u = (std::abs(n.x()) < 0.9f ? Vec3f::UnitX() : Vec3f::UnitY()).cross(n).normalized();
    return std::pair{u, Vec3f(n.cross(u))};
  };
  switch (g.kind) {
    case ColliderKind::kSphere:
      for (const Vec3f& n : std::array<Vec3f, 3>{Vec3f::UnitX(), Vec3f::UnitY(), Vec3f::UnitZ()}) {
        const auto [u, v] = across(n);
        drawCircle(draw, g.a + at, u, v, g.radius, kColour);
      }
      break;
    case ColliderKind::kCapsule: {
      const Vec3f axis = g.b - g.a;
      const auto [u, v] = across(axis.norm() > 0 ? Vec3f(axis.normalized()) : Vec3f::UnitY());
      for (const Vec3f& end : std::array<Vec3f, 2>{g.a, g.b}) drawCircle(draw, end + at, u, v, g.radius, kColour);
      for (const Vec3f& side : std::array<Vec3f, 4>{u, v, -u, -v})
        draw.line(draw.context, toV(g.a + at + g.radius * side), toV(g.b + at + g.radius * side), kColour);
      break;
    }
    case ColliderKind::kPlane: {
      const auto [u, v] = across(g.b);
      const Vec3f p = g.a + at;
      draw.line(draw.context, toV(p - u), toV(p + u), kColour);
      draw.line(draw.context, toV(p - v), toV(p + v), kColour);
      draw.line(draw.context, toV(p), toV(p + 0.1f * g.b), kColour);
      break;
    }
    case ColliderKind::kMesh:
      for (const auto& t : g.mesh->triangles)
        for (int k = 0; k < 3; ++k)
          draw.line(draw.context, toV(g.mesh->vertices[t[k]] + at), toV(g.mesh->vertices[t[(k + 1) % 3]] + at), kColour);
      break;
  }
}

void World::debugDraw(const DebugDraw& draw) const {
  WorldState& w = *state_;
  if (w.needsBake) crease::bake(w);  // constraint colours are the bake's
  const std::vector<Vec3f>& x = w.particles.position;
  if (draw.line && (draw.flags & kDrawConstraintColours))
    for (size_t r = 0; r + 1 < w.stretchSweep.start.size(); ++r)
      for (uint32_t e = w.stretchSweep.start[r]; e < w.stretchSweep.start[r + 1]; ++e)
        draw.line(draw.context, toV(x[w.edges.particles[e][0]]), toV(x[w.edges.particles[e][1]]),
                  rangeColour(r, w.stretchSweep));
  const StencilStore& ss = w.stencils;
  if (draw.line && ss.hasRestState() && (draw.flags & (kDrawDamage | kDrawCreases))) {
    float maxDamage = 0;
    for (float d : ss.damage) maxDamage = std::max(maxDamage, d);
    for (size_t s = 0; s < ss.size(); ++s) {
      const Vec3 a = toV(x[ss.particles[s][0]]), b = toV(x[ss.particles[s][1]]);
      if ((draw.flags & kDrawDamage) && ss.damage[s] > 0) {
        const float u = ss.damage[s] / maxDamage;  // 0 yellow .. 1 red
        draw.line(draw.context, a, b, 0xff0000ffu | (uint32_t(255.0f * (1.0f - u)) << 16));
      }
      if ((draw.flags & kDrawCreases) && ss.plasticCurvature[s] != ss.restCurvature[s])
        draw.line(draw.context, a, b, 0x3050ffffu);
    }
  }
  if (draw.point && (draw.flags & kDrawPins)) {
    for (size_t i = 0; i < x.size(); ++i)
      if (w.pinned[i]) draw.point(draw.context, toV(x[i]), 0xffffffffu);
    for (const HandleState& h : w.handles)
      if (h.driving)
        for (uint32_t i : h.particles) draw.point(draw.context, toV(x[i]), 0x00ff00ffu);
  }
  if (draw.line && (draw.flags & kDrawBoxes))
    for (const BoxState& b : w.boxes) {
      auto corner = [&](int k) {
        return Vec3{(k & 1) ? b.max.x() : b.min.x(), (k & 2) ? b.max.y() : b.min.y(), (k & 4) ? b.max.z() : b.min.z()};
      };
      for (int k = 0; k < 8; ++k)
        for (int axis : {1, 2, 4})
          if (!(k & axis)) draw.line(draw.context, corner(k), corner(k | axis), 0xa0a0a0ffu);
    }
  if (draw.line && (draw.flags & kDrawColliders))
    for (size_t c = 0; c < w.colliders.size(); ++c) drawCollider(draw, w.colliderRecords[c].geometry, w.colliders[c].translation);
}

}  // namespace crease
