# Google Benchmark binaries (built when DRAPE_BUILD_BENCHMARKS is ON).
add_executable(drape_core_bench core_bench.cpp)
target_link_libraries(drape_core_bench PRIVATE drape_runtime benchmark::benchmark)
drape_target_defaults(drape_core_bench)

