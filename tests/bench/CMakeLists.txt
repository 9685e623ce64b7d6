# Google Benchmark binaries (built when DRAPE_BUILD_BENCHMARKS is ON).
add_executable(drape_core_bench core_bench.cpp)
target_link_libraries(drape_core_bench PRIVATE drape_runtime benchmark::benchmark)
# The linear-system benchmarks time the core's internal LatticeSystem.
target_include_directories(drape_core_bench PRIVATE ${PROJECT_SOURCE_DIR}/server/core/src)
drape_target_defaults(drape_core_bench)

