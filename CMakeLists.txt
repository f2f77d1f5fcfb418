cmake_minimum_required(VERSION 3.20)
project(crease VERSION 0.1.0 LANGUAGES CXX)

option(CREASE_BUILD_TESTS "Build the Catch2 test suite (crease_tests)" ON)
option(CREASE_BUILD_BENCHMARKS "Build the Google Benchmark suite (crease_bench)" ON)
option(CREASE_BUILD_TOOLS "Build the crease command line" ON)
set(CREASE_SANITIZE "" CACHE STRING "Sanitizers for every target: empty, address (ASan + UBSan) or thread (TSan)")
option(CREASE_BUILD_FUZZERS "Build the libFuzzer targets (clang; with ASan + UBSan)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Release unless told otherwise, when built on its own (a host's add_subdirectory keeps the host's).
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# Same bits on every build: no fused multiply-add contraction, no fast-math.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(CREASE_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(CREASE_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
  # Debian's oneTBB is not built with TSan: worlds run their threads on std::thread workers
  # (the same ParallelFor interface a host job system uses), so TSan sees only our code.
  add_compile_definitions(CREASE_STD_THREADS)
elseif(NOT CREASE_SANITIZE STREQUAL "")
  message(FATAL_ERROR "CREASE_SANITIZE must be empty, address or thread")
endif()
if(CREASE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CREASE_BUILD_FUZZERS needs clang (CXX=clang++), and libclang-rt-14-dev")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
# METIS (Debian's libmetis-dev) orders the global step's factors: nested dissection leaves a
# grid's factor 29% to 35% sparser than AMD at 128^2 to 256^2 (docs/global_step.md).
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)

# The library is crease::crease; its target is crease_engine because `crease` is the command line.
add_library(crease_engine
  engine/src/world.cpp
  engine/src/sheets.cpp
  engine/src/bodies.cpp
  engine/src/bake.cpp
  engine/src/substep.cpp
  engine/src/strain_cap.cpp
  engine/src/world_io.cpp
  engine/src/sleep.cpp
  engine/src/refine.cpp
  engine/src/sheet_topology.cpp
  engine/src/grid.cpp
  systems/colouring_system.cpp
  systems/tether_system.cpp
  systems/jacobi_system.cpp
  systems/global_step_system.cpp
  systems/plasticity_system.cpp
  systems/self_collision_system.cpp
  systems/collider_system.cpp
  systems/sweep_avx2.cpp
  engine/src/diagnostics.cpp
  systems/intersection_check.cpp
)
add_library(crease::crease ALIAS crease_engine)
set_target_properties(crease_engine PROPERTIES EXPORT_NAME crease OUTPUT_NAME crease)
# The public headers use std::span: hosts compile them as C++20 (or later) too.
target_compile_features(crease_engine PUBLIC cxx_std_20)
target_include_directories(crease_engine
  PUBLIC  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/engine/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR})
# Eigen is header-only and stays inside: no public header uses it, so hosts need not have it
# (its headers only: a static library would pass a linked target on to the host's link).
# METIS is linked in (a static library passes it on to the host's link line, not its headers).
# oneTBB runs the world's threads inside: a host that brings its own job system links nothing
# of it by hand. crease::tbb_arena is what a host that includes <crease/tbb_arena.hpp> links.
target_include_directories(crease_engine SYSTEM PRIVATE ${METIS_INCLUDE_DIR}
  $<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(crease_engine PRIVATE TBB::tbb ${METIS_LIBRARY})
add_library(crease_tbb_arena INTERFACE)
add_library(crease::tbb_arena ALIAS crease_tbb_arena)
set_target_properties(crease_tbb_arena PROPERTIES EXPORT_NAME tbb_arena)
target_link_libraries(crease_tbb_arena INTERFACE crease_engine TBB::tbb)

# The package: find_package(crease CONFIG) gives crease::crease (headers under include/crease)
# and crease::tbb_arena.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS crease_engine crease_tbb_arena EXPORT creaseTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY engine/include/crease DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT creaseTargets NAMESPACE crease:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crease)
# The build tree is a package too: find_package(crease) with CMAKE_PREFIX_PATH (or crease_DIR)
# at the build directory, before any install.
export(EXPORT creaseTargets NAMESPACE crease:: FILE ${PROJECT_BINARY_DIR}/creaseTargets.cmake)
configure_package_config_file(cmake/creaseConfig.cmake.in ${PROJECT_BINARY_DIR}/creaseConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crease)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/creaseConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/creaseConfig.cmake ${PROJECT_BINARY_DIR}/creaseConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crease)

if(CREASE_BUILD_TOOLS OR CREASE_BUILD_TESTS OR CREASE_BUILD_BENCHMARKS OR CREASE_BUILD_FUZZERS)
  add_subdirectory(tools)
endif()
if(CREASE_BUILD_FUZZERS)
  foreach(target scene obj)
    add_executable(crease_fuzz_${target} tests/fuzz/${target}_fuzzer.cpp)
    target_link_libraries(crease_fuzz_${target} PRIVATE crease_scene)
    target_link_options(crease_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
if(CREASE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CREASE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
