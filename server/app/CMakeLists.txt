# Runtime support shared by the command-line tool, the tests and the benchmarks: threads, the
# served world and its simulation thread.
add_library(drape_runtime thread_pool.cpp served_world.cpp sim_service.cpp run_log.cpp)
target_include_directories(drape_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(drape_runtime PUBLIC drape::core drape_protocol Threads::Threads)
drape_target_defaults(drape_runtime)

# The exact intersection check of the tests and of drape bench contact: CGAL, header-only.
find_path(CGAL_INCLUDE_DIR CGAL/Exact_predicates_inexact_constructions_kernel.h REQUIRED)
add_library(drape_intersections intersections.cpp)
target_include_directories(drape_intersections PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(drape_intersections SYSTEM PRIVATE ${CGAL_INCLUDE_DIR})
target_link_libraries(drape_intersections PUBLIC drape::core)
drape_target_defaults(drape_intersections)
if(DRAPE_SANITIZE)
  # CGAL's MP_Float (its exact number type without GMP) shifts negative values left, which
  # UBSan reports; GCC defines that shift as the multiplication it means.
  target_compile_options(drape_intersections PRIVATE -fno-sanitize=shift)
endif()

# The tables, CSV and SVG plots of drape bench (and their tests).
add_library(drape_bench_report bench/report.cpp)
target_include_directories(drape_bench_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(drape_bench_report PUBLIC nlohmann_json::nlohmann_json)
drape_target_defaults(drape_bench_report)

add_executable(drape main.cpp run_command.cpp serve_command.cpp health_command.cpp bench/bench_command.cpp
                     bench/contact.cpp bench/drape_test.cpp bench/fabric.cpp bench/precision.cpp bench/skip.cpp bench/stability.cpp bench/stability_stress.cpp bench/stream.cpp
                     bench/throughput.cpp)
target_link_libraries(drape PRIVATE drape_runtime drape_intersections drape_bench_report drape_ws drape_ws_client drape::asio CLI11::CLI11)
target_compile_definitions(drape PRIVATE DRAPE_WEB_DIR="${DRAPE_WEB_DIR}" DRAPE_SCENE_DIR="${DRAPE_SCENE_DIR}"
                                         DRAPE_VERSION="${PROJECT_VERSION}")
drape_target_defaults(drape)
