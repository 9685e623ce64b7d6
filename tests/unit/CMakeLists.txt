include(GoogleTest)

add_executable(drape_core_tests
  test_analytic_spring.cpp
  test_collisions.cpp
  test_convergence.cpp
  test_determinism.cpp
  test_energy.cpp
  test_health.cpp
  test_skips.cpp
  test_stability.cpp
  test_statics.cpp
  test_validation.cpp
  test_wind.cpp
)
target_link_libraries(drape_core_tests PRIVATE drape_runtime GTest::gtest GTest::gtest_main)
drape_target_defaults(drape_core_tests)
gtest_discover_tests(drape_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)
