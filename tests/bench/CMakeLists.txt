# Google Benchmark binaries (built when DRAPE_BUILD_BENCHMARKS is ON).
add_executable(drape_core_bench core_bench.cpp)
target_link_libraries(drape_core_bench PRIVATE drape_runtime benchmark::benchmark)
drape_target_defaults(drape_core_bench)

# The network path of a real `drape serve` child process: a standalone program printing a table.
add_executable(drape_stream_bench stream_bench.cpp)
target_link_libraries(drape_stream_bench PRIVATE drape_ws_test_client CLI11::CLI11)
target_compile_definitions(drape_stream_bench PRIVATE DRAPE_BINARY="$<TARGET_FILE:drape>")
add_dependencies(drape_stream_bench drape)
drape_target_defaults(drape_stream_bench)
