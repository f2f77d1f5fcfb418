// World's API for the kinematic bodies: boxes, colliders and handles, with their keyframes.
#include "crease/world.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/src/world_internal.hpp"
#include "systems/kinematics_system.hpp"

namespace crease {
namespace {

Status checkKeys(const std::vector<Keyframe>& keys, const char* what) {
  for (size_t k = 0; k < keys.size(); ++k) {
    if (!std::isfinite(keys[k].time) || keys[k].time < 0 || !finite(keys[k].offset))
      return invalid(std::string(what) + " key " + std::to_string(k) + " must have a finite time >= 0 and a finite offset");
    if (k > 0 && keys[k].time < keys[k - 1].time)
      return invalid(std::string(what) + " key " + std::to_string(k) + " comes before the key preceding it");
  }
  return Status::success();
}

std::vector<KeyframeF> toKeys(const std::vector<Keyframe>& keys) {
  std::vector<KeyframeF> out;
  for (const Keyframe& k : keys) out.push_back({k.time, toF(k.offset)});
  return out;
}

}  // namespace

Status World::addBox(const BoxDesc& desc, BoxId* id) {
  WorldState& w = *state_;
  if (!finite(desc.min) || !finite(desc.max)) return invalid("box min and max must be finite (m)");
  if (desc.min.x > desc.max.x || desc.min.y > desc.max.y || desc.min.z > desc.max.z)
    return invalid("box min exceeds its max");
  if (!std::isfinite(desc.friction) || desc.friction < 0) return invalid("box friction must be non-negative and finite");
  if (Status s = checkKeys(desc.keys, "box"); !s.ok()) return s;
  BoxRecord rec{toF(desc.min), toF(desc.max), toKeys(desc.keys)};
  const Vec3f offset = evaluateKeys(rec.keys, w.time);
  w.boxes.push_back({rec.restMin + offset, rec.restMax + offset, Vec3f::Zero(), desc.friction});
  w.boxRecords.push_back(std::move(rec));
  wakeAll(w);  // it may have appeared on a sleeping sheet
  const uint32_t slot = w.boxIds.add(uint32_t(w.boxes.size() - 1));
  if (id) *id = BoxId{slot, w.boxIds.generation[slot]};
  return Status::success();
}

Status World::removeBox(BoxId id) {
  WorldState& w = *state_;
  const uint32_t d = w.boxIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("box");
  w.boxes.erase(w.boxes.begin() + d);
  w.boxRecords.erase(w.boxRecords.begin() + d);
  w.boxIds.remove(id.index);
  w.contacts.clear();
  wakeAll(w);  // a sheet it held up falls
  return Status::success();
}

// Two keys, from now (what `current` is) to `seconds` later: a motion the host steers.
static std::vector<KeyframeF> keysTo(double now, const Vec3f& current, const Vec3f& target, float seconds) {
  return {{float(now), current}, {float(now + seconds), target}};
}

Status World::setBoxTarget(BoxId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.boxIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("box");
  if (!finite(offset)) return invalid("box target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("box target seconds must be >= 0 and finite");
  BoxRecord& r = w.boxRecords[d];
  r.keys = keysTo(w.time, w.boxes[d].min - r.restMin, toF(offset), seconds);
  return Status::success();
}

// A collider's shape where it was added, checked: an error names the field.
static Status colliderGeometry(const ColliderDesc& d, ColliderGeometry* out) {
  ColliderGeometry g;
  const auto sized = [&](const char* what) -> Status {
    if (!std::isfinite(d.radius) || d.radius <= 0) return invalid(std::string(what) + " radius must be positive and finite (m)");
    return Status::success();
  };
  switch (d.shape) {
    case ColliderShape::kSphere:
      if (!finite(d.center)) return invalid("sphere center must be finite (m)");
      if (Status s = sized("sphere"); !s.ok()) return s;
      g.kind = ColliderKind::kSphere, g.a = toF(d.center), g.radius = d.radius;
      g.lo = g.a.array() - g.radius, g.hi = g.a.array() + g.radius;
      break;
    case ColliderShape::kCapsule:
      if (!finite(d.a) || !finite(d.b)) return invalid("capsule a and b must be finite (m)");
      if (Status s = sized("capsule"); !s.ok()) return s;
      g.kind = ColliderKind::kCapsule, g.a = toF(d.a), g.b = toF(d.b), g.radius = d.radius;
      g.lo = g.a.cwiseMin(g.b).array() - g.radius, g.hi = g.a.cwiseMax(g.b).array() + g.radius;
      break;
    case ColliderShape::kPlane: {
      const Vec3f n = toF(d.normal);
      if (!finite(d.point)) return invalid("plane point must be finite (m)");
      if (!n.allFinite() || !(n.norm() > 0) || !std::isfinite(n.norm())) return invalid("plane normal must be finite and non-zero");
      g.kind = ColliderKind::kPlane, g.a = toF(d.point), g.b = n.normalized();
      g.lo = Vec3f::Constant(-INFINITY), g.hi = Vec3f::Constant(INFINITY);
      break;
    }
    case ColliderShape::kMesh: {
      if (d.vertices.empty() || d.triangles.empty()) return invalid("mesh collider needs vertices and triangles");
      std::vector<Vec3f> v;
      for (size_t k = 0; k < d.vertices.size(); ++k) {
        if (!finite(d.vertices[k])) return invalid("mesh collider vertex " + std::to_string(k) + " must be finite (m)");
        v.push_back(toF(d.vertices[k]));
      }
      for (size_t t = 0; t < d.triangles.size(); ++t) {
        const auto& tri = d.triangles[t];
        for (uint32_t i : tri)
          if (i >= v.size())
            return invalid("mesh collider triangle " + std::to_string(t) + " names vertex " + std::to_string(i) +
                           " (there are " + std::to_string(v.size()) + ")");
        const float area2 = (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]).norm();
        if (!(area2 > 0) || !std::isfinite(area2)) return invalid("mesh collider triangle " + std::to_string(t) + " has no area");
      }
      g.kind = ColliderKind::kMesh;
      g.mesh = std::make_shared<const MeshBvh>(std::move(v), d.triangles);
      g.lo = g.mesh->nodes[0].lo, g.hi = g.mesh->nodes[0].hi;
      break;
    }
    default:
      return invalid("collider shape is not one of sphere, capsule, plane, mesh");
  }
  *out = std::move(g);
  return Status::success();
}

Status World::addCollider(const ColliderDesc& desc, ColliderId* id) {
  WorldState& w = *state_;
  ColliderRecord rec;
  if (Status s = colliderGeometry(desc, &rec.geometry); !s.ok()) return s;
  if (!std::isfinite(desc.friction) || desc.friction < 0) return invalid("collider friction must be non-negative and finite");
  if (Status s = checkKeys(desc.keys, "collider"); !s.ok()) return s;
  rec.keys = toKeys(desc.keys);
  w.colliders.push_back({evaluateKeys(rec.keys, w.time), Vec3f::Zero(), desc.friction});
  w.colliderRecords.push_back(std::move(rec));
  w.colliderTouch.emplace_back();
  wakeAll(w);
  const uint32_t slot = w.colliderIds.add(uint32_t(w.colliders.size() - 1));
  if (id) *id = ColliderId{slot, w.colliderIds.generation[slot]};
  return Status::success();
}

Status World::removeCollider(ColliderId id) {
  WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  w.colliders.erase(w.colliders.begin() + d);
  w.colliderRecords.erase(w.colliderRecords.begin() + d);
  w.colliderTouch.erase(w.colliderTouch.begin() + d);
  w.colliderIds.remove(id.index);
  w.contacts.clear();
  wakeAll(w);
  return Status::success();
}

Status World::setColliderTarget(ColliderId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  if (!finite(offset)) return invalid("collider target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("collider target seconds must be >= 0 and finite");
  w.colliderRecords[d].keys = keysTo(w.time, w.colliders[d].translation, toF(offset), seconds);
  return Status::success();
}

Status World::colliderContact(ColliderId id, ColliderContact* out) const {
  const WorldState& w = *state_;
  const uint32_t d = w.colliderIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("collider");
  const ColliderTouch& t = w.colliderTouch[d];
  if (out) *out = {t.particles, {float(t.impulse.x()), float(t.impulse.y()), float(t.impulse.z())}};
  return Status::success();
}

Status World::addHandle(const HandleDesc& desc, HandleId* id) {
  WorldState& w = *state_;
  const SheetRecord* sheet = findSheet(w, desc.sheet);
  if (!sheet) return Status::error(StatusCode::kStaleId, "no such sheet");
  if (desc.particles.empty()) return invalid("a handle needs at least one particle");
  if (std::isnan(desc.release) || desc.release < 0) return invalid("handle release must be a time >= 0 (s)");
  if (Status s = checkKeys(desc.keys, "handle"); !s.ok()) return s;
  HandleState h;
  for (uint32_t local : desc.particles) {
    if (local >= sheet->particleCount)
      return invalid("handle particle " + std::to_string(local) + " is out of range (the sheet has " +
                     std::to_string(sheet->particleCount) + ")");
    const uint32_t i = sheet->particleBegin + sheet->slot(local);
    for (const HandleState& other : w.handles)
      if (other.driving && std::find(other.particles.begin(), other.particles.end(), i) != other.particles.end())
        return invalid("handle particle " + std::to_string(local) + " is already driven by another handle");
    if (std::find(h.particles.begin(), h.particles.end(), i) != h.particles.end())
      return invalid("handle particle " + std::to_string(local) + " is listed twice");
    h.particles.push_back(i);
  }
  for (uint32_t i : h.particles) h.anchor.push_back(desc.offsetsFromRest ? w.particles.rest[i] : w.particles.position[i]);
  h.keys = toKeys(desc.keys);
  h.release = desc.release;
  for (uint32_t i : h.particles) {
    h.releasedInverseMass.push_back(w.particles.inverseMass(i));
    w.particles.setInverseMass(i, 0.0f);  // kinematic while driven
  }
  wakeSheet(w, w.sheetIds.find(desc.sheet.index, desc.sheet.generation));
  w.handles.push_back(std::move(h));  // (tethers skip particles a handle drives)
  const uint32_t slot = w.handleIds.add(uint32_t(w.handles.size() - 1));
  if (id) *id = HandleId{slot, w.handleIds.generation[slot]};
  return Status::success();
}

Status World::removeHandle(HandleId id) {
  WorldState& w = *state_;
  const uint32_t d = w.handleIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("handle");
  const HandleState& h = w.handles[d];
  wakeSheet(w, sheetOfParticle(w, h.particles[0]));
  if (h.driving)
    for (size_t k = 0; k < h.particles.size(); ++k) w.particles.setInverseMass(h.particles[k], h.releasedInverseMass[k]);
  w.handles.erase(w.handles.begin() + d);
  w.handleIds.remove(id.index);
  return Status::success();
}

Status World::setHandleTarget(HandleId id, Vec3 offset, float seconds) {
  WorldState& w = *state_;
  const uint32_t d = w.handleIds.find(id.index, id.generation);
  if (d == IdSlots::kFree) return staleId("handle");
  if (!finite(offset)) return invalid("handle target must be finite (m)");
  if (!std::isfinite(seconds) || seconds < 0) return invalid("handle target seconds must be >= 0 and finite");
  HandleState& h = w.handles[d];
  if (!h.driving) return invalid("the handle has been released");
  wakeSheet(w, sheetOfParticle(w, h.particles[0]));
  h.keys = keysTo(w.time, evaluateKeys(h.keys, w.time), toF(offset), seconds);
  return Status::success();
}

}  // namespace crease
