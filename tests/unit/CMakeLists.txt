include(GoogleTest)

add_executable(drape_core_tests
  test_analytic_spring.cpp
  test_buckling.cpp
  test_cloth_contact.cpp
  test_collisions.cpp
  test_convergence.cpp
  test_determinism.cpp
  test_energy.cpp
  test_fabric.cpp
  test_health.cpp
  test_implicit.cpp
  test_intersections.cpp
  test_measure.cpp
  test_patch_tree.cpp
  test_shapes.cpp
  test_skips.cpp
  test_stability.cpp
  test_statics.cpp
  test_validation.cpp
  test_wind.cpp
)
target_link_libraries(drape_core_tests PRIVATE drape_runtime drape_intersections GTest::gtest GTest::gtest_main)
# test_measure.cpp and test_patch_tree.cpp check internal parts of the core directly.
target_include_directories(drape_core_tests PRIVATE ${PROJECT_SOURCE_DIR}/server/core/src)
drape_target_defaults(drape_core_tests)
gtest_discover_tests(drape_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

# The protocol codec, the static file server and the served world (no sockets).
add_executable(drape_server_tests
  test_bench_report.cpp
  test_frame_codec.cpp
  test_protocol_messages.cpp
  test_served_world.cpp
  test_static_files.cpp
)
target_link_libraries(drape_server_tests PRIVATE drape_runtime drape_protocol drape_bench_report GTest::gtest
                                                 GTest::gtest_main)
target_compile_definitions(drape_server_tests PRIVATE DRAPE_PROTOCOL_DIR="${PROJECT_SOURCE_DIR}/protocol")
drape_target_defaults(drape_server_tests)
gtest_discover_tests(drape_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server)
