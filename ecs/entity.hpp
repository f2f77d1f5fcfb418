#pragma once
// Entity handles: an index into a table plus a generation, so that a handle
// kept after its entity was removed is recognised as stale instead of aliasing
// whatever took its slot.
#include <cstdint>
#include <vector>

namespace crease {

struct Entity {
  uint32_t index = UINT32_MAX;
  uint32_t generation = 0;
  friend bool operator==(Entity, Entity) = default;
};

// Slot table that hands out Entities and recognises stale ones.
// Iteration is by slot index: removal never reorders live entities (determinism).
template <class T>
class EntityTable {
 public:
  Entity add(T value) {
    slots_.push_back({std::move(value), 0, true});
    return {static_cast<uint32_t>(slots_.size() - 1), 0};
  }
  bool contains(Entity e) const {
    return e.index < slots_.size() && slots_[e.index].alive && slots_[e.index].generation == e.generation;
  }
  T& operator[](Entity e) { return slots_[e.index].value; }
  const T& operator[](Entity e) const { return slots_[e.index].value; }

  template <class F>
  void forEach(F&& f) {
    for (auto& s : slots_)
      if (s.alive) f(s.value);
  }
  template <class F>
  void forEach(F&& f) const {
    for (const auto& s : slots_)
      if (s.alive) f(s.value);
  }
  size_t liveCount() const {
    size_t n = 0;
    for (const auto& s : slots_) n += s.alive;
    return n;
  }

 private:
  struct Slot {
    T value;
    uint32_t generation;
    bool alive;
  };
  std::vector<Slot> slots_;
};

}  // namespace crease
