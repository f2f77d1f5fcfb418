#pragma once
// Box collision (DESIGN 1.5): axis-aligned boxes, static or kinematic.
// A particle whose predicted position is inside a box (grown by a detection margin)
// gets a contact on one face: the face its motion relative to the box crossed, or the
// nearest face if it started the substep inside. Relative motion matters: a box moving
// metres per step must not tunnel through a thin sheet. The contact is the inequality
// n . p >= offset, projected in the Gauss-Seidel sweep together with Coulomb friction
// (static and kinetic, one coefficient) on the slip relative to the box over the substep.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ecs/particle_store.hpp"

namespace crease {

struct BoxState {
  Vec3f min, max;      // m, at the end of the substep
  Vec3f displacement;  // m, over the substep
  float friction;      // Coulomb coefficient
};

// A contact with a box or a collider (collider_system.hpp): the inequality n . p >= offset.
struct Contact {
  uint32_t particle;
  uint32_t body;       // the box's index, or the number of boxes plus the collider's
  Vec3f normal;        // outward
  float offset;        // the contact holds n . p >= offset
  float friction;
  Vec3f displacement;  // the body's over the substep, m: friction acts on the slip relative to it
  float normalShift;   // accumulated normal correction this substep, m
  Vec3f frictionShift; // total tangential correction by friction this substep, m
};

// Face of `box` to project particle position p onto, given its start position s in the
// box's end-of-substep frame. Returns axis * 2 + (1 for the max face, 0 for the min face).
inline int chooseBoxFace(const BoxState& box, const Vec3f& s, const Vec3f& p) {
  bool startOutside = false;
  int best = 0;
  float bestT = -INFINITY;
  for (int a = 0; a < 3; ++a) {
    const bool below = s[a] < box.min[a], above = s[a] > box.max[a];
    if (!below && !above) continue;
    startOutside = true;
    const float face = below ? box.min[a] : box.max[a];
    const float travel = p[a] - s[a];
    // Slab entry time along the segment s -> p; the face entered last is the one crossed.
    // Moving away from (or along) a face never enters its slab: that axis separates.
    const bool toward = below ? travel > 0.0f : travel < 0.0f;
    const float t = toward ? (face - s[a]) / travel : INFINITY;
    if (t > bestT) {
      bestT = t;
      best = a * 2 + (above ? 1 : 0);
    }
  }
  if (startOutside) return best;
  float nearest = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const float dMin = p[a] - box.min[a], dMax = box.max[a] - p[a];
    if (dMin < nearest) nearest = dMin, best = a * 2;
    if (dMax < nearest) nearest = dMax, best = a * 2 + 1;
  }
  return best;
}

// Does the segment s -> p pass through the box [lo, hi]? (slab test)
inline bool segmentCrossesBox(const Vec3f& s, const Vec3f& p, const Vec3f& lo, const Vec3f& hi) {
  float t0 = 0.0f, t1 = 1.0f;
  for (int a = 0; a < 3; ++a) {
    const float d = p[a] - s[a];
    if (d == 0.0f) {
      if (s[a] < lo[a] || s[a] > hi[a]) return false;
      continue;
    }
    float ta = (lo[a] - s[a]) / d, tb = (hi[a] - s[a]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Appends particle i's contact with box b (grown by `margin` to lo, hi) if it is inside it
// or crossed it over the substep.
inline void findBoxContact(const ParticleStore& ps, uint32_t i, const BoxState& box, uint32_t b, const Vec3f& lo,
                           const Vec3f& hi, float radius, float friction, std::vector<Contact>& contacts) {
  const Vec3f p = ps.p(i);
  const Vec3f s = ps.position[i] + box.displacement;
  const bool inside = !((p.array() < lo.array()).any() || (p.array() > hi.array()).any());
  if (!inside && !segmentCrossesBox(s, p, lo, hi)) return;
  const int face = chooseBoxFace(box, s, p);
  const int axis = face / 2;
  Vec3f n = Vec3f::Zero();
  float offset;
  if (face % 2) {
    n[axis] = 1.0f;
    offset = box.max[axis] + radius;
  } else {
    n[axis] = -1.0f;
    offset = radius - box.min[axis];
  }
  contacts.push_back({i, b, n, offset, friction, box.displacement, 0.0f, Vec3f::Zero()});
}

// Appends contacts for particles whose predicted position is inside a box (grown by
// `margin`) or whose motion relative to the box passed through it during the substep.
// The contact's friction is the larger of the box's and the sheet's coefficients.
inline void findBoxContacts(const ParticleStore& ps, size_t begin, size_t end, const std::vector<BoxState>& boxes,
                            float margin, float radius, float sheetFriction, std::vector<Contact>& contacts) {
  for (uint32_t b = 0; b < boxes.size(); ++b) {
    const BoxState& box = boxes[b];
    const Vec3f lo = box.min.array() - margin, hi = box.max.array() + margin;
    for (size_t i = begin; i < end; ++i)
      if (ps.inverseMass(i) != 0.0f)
        findBoxContact(ps, uint32_t(i), box, b, lo, hi, radius, std::max(box.friction, sheetFriction), contacts);
  }
}

// One Gauss-Seidel pass over the contacts: push out along the face normal, then Coulomb
// friction inside the same sweep so the other constraints see it. The friction correction
// is kept as a total for the substep and capped at mu times the accumulated normal
// correction: the slip that friction would leave is s_free = s - F (F: correction so far);
// the new total is -s_free when |s_free| <= mu N (stick), else -s_free mu N / |s_free| (slide).
// Recomputing the total, never adding to it, makes repeated iterations count friction once.
inline void solveContacts(ParticleStore& ps, std::vector<Contact>& contacts) {
  for (Contact& c : contacts) {
    auto p = ps.p(c.particle);
    const float depth = c.offset - c.normal.dot(p);
    if (depth > 0.0f) {
      p += depth * c.normal;
      c.normalShift += depth;
    }
    if (c.normalShift <= 0.0f || c.friction == 0.0f) continue;
    const Vec3f slip = p - ps.position[c.particle] - c.displacement;
    const Vec3f free = slip - c.normal.dot(slip) * c.normal - c.frictionShift;
    const float length = free.norm();
    const float limit = c.friction * c.normalShift;
    const Vec3f total = length <= limit ? Vec3f(-free) : Vec3f(-free * (limit / length));
    p += total - c.frictionShift;
    c.frictionShift = total;
  }
}

}  // namespace crease
