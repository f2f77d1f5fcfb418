#pragma once
// Plain types of the public API: no Eigen or TBB types cross it.
#include <cstdint>
#include <string>
#include <utility>

namespace crease {

struct Vec3 {
  float x = 0, y = 0, z = 0;
};

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // a parameter is out of range, non-finite or malformed; nothing changed
  kInvalidMesh,      // a mesh is degenerate, non-manifold or badly indexed; nothing changed
  kStaleId,          // an id names an entity that does not exist (any more)
  kNonFinite,        // the simulation produced a non-finite value
};

// Result of an API call. Functions that fail leave the world as it was.
struct [[nodiscard]] Status {
  StatusCode code = StatusCode::kOk;
  std::string message;

  bool ok() const { return code == StatusCode::kOk; }
  static Status success() { return {}; }
  static Status error(StatusCode c, std::string m) { return {c, std::move(m)}; }
};

// Entity ids: index plus generation, so a stale id is caught (World::isValid). A default id
// names nothing.
struct SheetId {
  uint32_t index = UINT32_MAX, generation = 0;
  friend bool operator==(const SheetId&, const SheetId&) = default;
};
struct BoxId {
  uint32_t index = UINT32_MAX, generation = 0;
  friend bool operator==(const BoxId&, const BoxId&) = default;
};
struct HandleId {
  uint32_t index = UINT32_MAX, generation = 0;
  friend bool operator==(const HandleId&, const HandleId&) = default;
};
struct ColliderId {
  uint32_t index = UINT32_MAX, generation = 0;
  friend bool operator==(const ColliderId&, const ColliderId&) = default;
};

}  // namespace crease
