#pragma once
#include <stdexcept>
#include <string>

namespace crease {

// Bad input found by the tools: the message names the file and the field or element.
// Turned into a message on stderr and exit code 2 by the command line.
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace crease
