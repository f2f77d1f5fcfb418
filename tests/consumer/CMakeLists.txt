# A host project: builds tools/examples/embed.cpp against Crease, found as an installed
# package or a build tree (find_package) or as a source tree (add_subdirectory, CREASE_SOURCE).
cmake_minimum_required(VERSION 3.20)
project(crease_consumer LANGUAGES CXX)
# No CMAKE_CXX_STANDARD here: crease::crease carries C++20 to its hosts (tested by building so).
if(CREASE_SOURCE)
  set(CREASE_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(CREASE_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
  set(CREASE_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
  add_subdirectory(${CREASE_SOURCE} crease)
else()
  find_package(crease CONFIG REQUIRED)
endif()
add_executable(embed ${CMAKE_CURRENT_SOURCE_DIR}/../../tools/examples/embed.cpp)
target_link_libraries(embed PRIVATE crease::tbb_arena)  # it passes its own oneTBB arena
