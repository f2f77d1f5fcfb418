find_package(Catch2 2.13 REQUIRED)
include(Catch)

file(GLOB_RECURSE CREASE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER CREASE_TEST_SOURCES EXCLUDE REGEX "/(fuzz|consumer|api)/")  # libFuzzer targets, host projects
add_executable(crease_tests ${CREASE_TEST_SOURCES})
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(crease_tests PRIVATE crease_scene Catch2::Catch2 nlohmann_json::nlohmann_json)
target_include_directories(crease_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(crease_tests PRIVATE
  CREASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CREASE_BIN="$<TARGET_FILE:crease>"
  CREASE_STRESS_BIN="$<TARGET_FILE:crease_stress>")
if(NOT CREASE_BUILD_TOOLS)
  message(FATAL_ERROR "CREASE_BUILD_TESTS needs CREASE_BUILD_TOOLS (the tests run the command line)")
endif()
add_dependencies(crease_tests crease crease_stress)
# --warn NoTests: a ctest entry whose filter matches no test case fails instead of passing
# empty (a ';' in a test name splits it into two such entries: four tests never ran so).
catch_discover_tests(crease_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR} TEST_SPEC "~[long]" EXTRA_ARGS --warn NoTests)
# Tests tagged [long] (converged runs: 8 to 111 s here; the stress suite runs 14x slower under ASan)
# are labelled `long`, so .ci/run's sanitized pass can leave them out.
catch_discover_tests(crease_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR} TEST_SPEC "[long]" EXTRA_ARGS --warn NoTests
                     PROPERTIES LABELS long)

# The embedding example, and a host project built against the installed package and against
# the source tree (labelled `package`: they configure and build a project of their own).
add_test(NAME "example: tools/examples/embed runs a host loop on the host's arena" COMMAND crease_embed_example)
add_test(NAME "example: tools/examples/game_loop rolls a ball through paper and lifts a grabbed corner" COMMAND crease_game_loop)
# The codebase's size and layering limits (file lengths, the substep's schedule, includes, README).
add_test(NAME "layout: files, the substep's schedule, layering and README within their limits (tools/check_layout)"
  COMMAND ${PROJECT_SOURCE_DIR}/tools/check_layout ${PROJECT_SOURCE_DIR})
# The accuracy sweep's tool, on a handful of runs: every run must give a finite error.
add_test(NAME "accuracy: tools/accuracy_speed --quick writes its CSV with a number in every row"
  COMMAND ${PROJECT_SOURCE_DIR}/tools/accuracy_speed --quick --out ${PROJECT_BINARY_DIR}/accuracy-quick
    --bin ${PROJECT_BINARY_DIR}/bin)
# The defaults (the engine's, asked through `crease run`) lie on the front of the committed sweep.
add_test(NAME "accuracy: the defaults lie on the Pareto front of the committed sweep (tools/accuracy_chart --check)"
  COMMAND ${PROJECT_SOURCE_DIR}/tools/accuracy_chart --check ${PROJECT_SOURCE_DIR}/benchmarks/results
    ${PROJECT_BINARY_DIR}/bin)
foreach(mode install build-tree subdirectory)
  add_test(NAME "package: a host project builds and runs against crease (${mode})"
    COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DBUILD=${PROJECT_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
      -DWORK=${PROJECT_BINARY_DIR}/consumer-${mode} -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties("package: a host project builds and runs against crease (${mode})" PROPERTIES LABELS package)
endforeach()

# crease_view under a virtual X display with Mesa's software renderer (no GPU needed).
find_program(XVFB_RUN xvfb-run)
if(TARGET crease_view AND XVFB_RUN)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  foreach(check screenshot drag keys bad-scene no-display)
    set(name_screenshot "viewer: seed_fold under xvfb-run writes a 1280 x 720 picture of the sheet and the panel")
    set(name_drag "viewer: a scripted drag moves hang.json's free corner to its target, and the sheet follows")
    set(name_keys "viewer: keys and grabs in any order (a box, a reset mid-grab, a second button) run clean")
    set(name_bad-scene "viewer: a scene that fails to load shows its error in the window and on stderr, exit 2")
    set(name_no-display "viewer: without a display it exits 2 with a message")
    add_test(NAME "${name_${check}}"
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/test_viewer.py $<TARGET_FILE:crease_view>
                     ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/viewer-${check} ${check})
    # One virtual display at a time: xvfb-run -a races for a free display number.
    set_tests_properties("${name_${check}}" PROPERTIES LABELS viewer RESOURCE_LOCK xvfb)
  endforeach()
endif()

# Status is [[nodiscard]]: a host that drops one does not compile under -Werror=unused-result,
# and the same host checking it does.
foreach(host ignores_status checks_status)
  add_test(NAME "api: ${host}.cpp under -Werror=unused-result"
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -Werror=unused-result
            -I${PROJECT_SOURCE_DIR}/engine/include ${CMAKE_CURRENT_SOURCE_DIR}/api/${host}.cpp)
endforeach()
set_tests_properties("api: ignores_status.cpp under -Werror=unused-result" PROPERTIES
  PASS_REGULAR_EXPRESSION "unused-result")
