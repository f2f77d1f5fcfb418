// Reading a JSON scene field by field: each value knows its dotted path, so a bad one is named.
#pragma once

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "crease/world.hpp"
#include "tools/scene_error.hpp"

namespace crease::scene_field {

using Json = nlohmann::json;

// A position in the document: the JSON value and its dotted path, for messages.
struct Field {
  const Json& value;
  std::string path;
  const std::string& file;

  [[noreturn]] void fail(const std::string& what) const {
    throw SceneError(file + ": " + (path.empty() ? std::string("scene") : path) + ": " + what);
  }
  std::string child(const std::string& key) const { return path.empty() ? key : path + "." + key; }

  const Json& object(std::initializer_list<const char*> allowed) const {
    if (!value.is_object()) fail("must be an object");
    for (const auto& item : value.items()) {
      const std::string& key = item.key();  // (clang 14 cannot capture a structured binding)
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Field{item.value(), child(key), file}.fail("unknown field (known here: " + list + ")");
      }
    }
    return value;
  }
  bool has(const char* key) const { return value.contains(key); }
  Field operator[](const char* key) const { return {value.at(key), child(key), file}; }
  Field at(size_t i) const { return {value.at(i), path + "[" + std::to_string(i) + "]", file}; }

  double number() const {
    if (!value.is_number()) fail("must be a number");
    const double v = value.get<double>();
    if (!std::isfinite(v) || std::abs(v) > 3.4e38) fail("must be finite");
    return v;
  }
  double positive() const {
    const double v = number();
    if (v <= 0) fail("must be positive (got " + value.dump() + ")");
    return v;
  }
  double nonNegative() const {
    const double v = number();
    if (v < 0) fail("must be non-negative (got " + value.dump() + ")");
    return v;
  }
  double nonNegativeBelow(double limit) const {  // compared as the float the solver keeps
    const double v = nonNegative();
    if (float(v) >= float(limit))
      fail("must be below " + (std::ostringstream() << limit).str() + " (got " + value.dump() + ")");
    return v;
  }
  bool boolean() const {
    if (!value.is_boolean()) fail("must be true or false");
    return value.get<bool>();
  }
  int64_t integer(int64_t lo, int64_t hi) const {
    if (!value.is_number_integer()) fail("must be an integer");
    if (value.is_number_unsigned() && value.get<uint64_t>() > uint64_t(INT64_MAX)) fail("is too large");
    const int64_t v = value.get<int64_t>();
    if (v < lo || v > hi) fail("must be between " + std::to_string(lo) + " and " + std::to_string(hi) + " (got " +
                               std::to_string(v) + ")");
    return v;
  }
  std::string string() const {
    if (!value.is_string()) fail("must be a string");
    return value.get<std::string>();
  }
  size_t arraySize(size_t lo, size_t hi) const {
    if (!value.is_array()) fail("must be an array");
    if (value.size() < lo || value.size() > hi) {
      if (lo == hi) fail("must have " + std::to_string(lo) + " elements");
      fail("must have between " + std::to_string(lo) + " and " + std::to_string(hi) + " elements");
    }
    return value.size();
  }
  Vec3 vec3() const {
    arraySize(3, 3);
    return {float(at(0).number()), float(at(1).number()), float(at(2).number())};
  }
};

}  // namespace crease::scene_field
