// libFuzzer target: OBJ text -> parse -> add as a sheet. A bad mesh must end in a SceneError
// or a non-ok Status naming the element, never a crash, a hang or another exception.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "crease/world.hpp"
#include "tools/obj_loader.hpp"
#include "tools/scene_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const crease::ObjMesh mesh = crease::parseObj(in, "fuzz.obj", 2000);
    crease::SheetDesc sheet;
    sheet.positions = mesh.positions;
    sheet.triangles = mesh.triangles;
    crease::World world;
    crease::SheetId id;
    if (world.addSheet(sheet, &id).ok()) world.step(1.0f / 60.0f);
  } catch (const crease::SceneError&) {
  }
  return 0;
}
