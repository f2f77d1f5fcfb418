// Must not compile under -Werror=unused-result: Status is [[nodiscard]] (tests/CMakeLists.txt).
#include <crease/crease.hpp>

int main() {
  crease::World world;
  world.setGravity({0, -9.81f, 0});
}
