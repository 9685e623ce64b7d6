# Runtime support shared by the command-line tool, the tests and the benchmarks.
add_library(drape_runtime thread_pool.cpp)
target_include_directories(drape_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(drape_runtime PUBLIC drape::core Threads::Threads)
drape_target_defaults(drape_runtime)

add_executable(drape main.cpp run_command.cpp)
target_link_libraries(drape PRIVATE drape_runtime CLI11::CLI11)
drape_target_defaults(drape)
