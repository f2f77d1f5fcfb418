find_package(nlohmann_json 3 REQUIRED)

# Scene files, OBJ meshes, the scene runner and pictures: shared by the command line,
# the tests and the benchmarks.
add_library(crease_scene STATIC scene.cpp obj_loader.cpp scene_runner.cpp render.cpp stress.cpp)
target_include_directories(crease_scene PUBLIC ${PROJECT_SOURCE_DIR})
# Tools, tests and benchmarks also reach the engine's internals (which use Eigen).
target_link_libraries(crease_scene PUBLIC crease::crease Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)

if(CREASE_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  add_executable(crease cli/main.cpp)
  target_link_libraries(crease PRIVATE crease_scene CLI11::CLI11)
  add_executable(crease_reference reference_tool.cpp)
  target_link_libraries(crease_reference PRIVATE crease_scene)
  add_executable(crease_stress stress_main.cpp)
  target_link_libraries(crease_stress PRIVATE crease_scene CLI11::CLI11)
  target_compile_definitions(crease_stress PRIVATE CREASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(crease_embed_example examples/embed.cpp)
  target_link_libraries(crease_embed_example PRIVATE crease::crease)
endif()
