// The same host, checking the Status: compiles under -Werror=unused-result.
#include <crease/crease.hpp>

int main() {
  crease::World world;
  return world.setGravity({0, -9.81f, 0}).ok() ? 0 : 1;
}
