find_package(nlohmann_json 3 REQUIRED)

# Scene files, OBJ meshes, the scene runner and pictures: shared by the command line,
# the tests and the benchmarks.
add_library(crease_scene STATIC scene.cpp obj_loader.cpp scene_runner.cpp render.cpp stress.cpp)
target_include_directories(crease_scene PUBLIC ${PROJECT_SOURCE_DIR})
# Tools, tests and benchmarks also reach the engine's internals (which use Eigen).
target_link_libraries(crease_scene PUBLIC crease::tbb_arena Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)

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
  target_link_libraries(crease_embed_example PRIVATE crease::tbb_arena)
  add_executable(crease_game_loop examples/game_loop.cpp)
  target_link_libraries(crease_game_loop PRIVATE crease::crease)  # no oneTBB of its own
endif()

# crease_view (tools/viewer): a window to fold paper by hand. Optional: built when GLFW, Dear
# ImGui (with its GLFW and OpenGL 3 backends) and OpenGL are installed (tools/setup installs
# them), so the library and the command line build without a display.
if(CREASE_BUILD_TOOLS)
  find_package(glfw3 3.3 QUIET)
  set(OpenGL_GL_PREFERENCE GLVND)
  find_package(OpenGL QUIET)
  find_path(IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui)
  find_library(IMGUI_LIBRARY imgui)
  find_library(STB_LIBRARY stb)  # Debian's imgui takes its font rasteriser from libstb
  if(glfw3_FOUND AND OpenGL_FOUND AND IMGUI_INCLUDE_DIR AND IMGUI_LIBRARY AND STB_LIBRARY)
    set(CREASE_VIEWER_DEFAULT ON)
  else()
    set(CREASE_VIEWER_DEFAULT OFF)
  endif()
  option(CREASE_BUILD_VIEWER "Build crease_view (needs GLFW, Dear ImGui and OpenGL)" ${CREASE_VIEWER_DEFAULT})
  if(CREASE_BUILD_VIEWER)
    add_executable(crease_view viewer/main.cpp viewer/session.cpp)
    target_include_directories(crease_view SYSTEM PRIVATE ${IMGUI_INCLUDE_DIR})
    target_link_libraries(crease_view PRIVATE crease_scene CLI11::CLI11 ${IMGUI_LIBRARY} ${STB_LIBRARY} glfw OpenGL::GL ${CMAKE_DL_LIBS})
  endif()
endif()
