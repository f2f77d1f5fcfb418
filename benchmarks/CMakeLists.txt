find_package(benchmark REQUIRED)
add_executable(crease_bench step_benchmark.cpp)
target_link_libraries(crease_bench PRIVATE crease_scene benchmark::benchmark)
