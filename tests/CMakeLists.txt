find_package(Catch2 2.13 REQUIRED)
include(Catch)

file(GLOB_RECURSE CREASE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(crease_tests ${CREASE_TEST_SOURCES})
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(crease_tests PRIVATE crease_scene Catch2::Catch2 nlohmann_json::nlohmann_json)
target_include_directories(crease_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(crease_tests PRIVATE
  CREASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CREASE_BIN="$<TARGET_FILE:crease>")
if(NOT CREASE_BUILD_TOOLS)
  message(FATAL_ERROR "CREASE_BUILD_TESTS needs CREASE_BUILD_TOOLS (the tests run the command line)")
endif()
add_dependencies(crease_tests crease)
catch_discover_tests(crease_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
