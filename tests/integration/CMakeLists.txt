# End-to-end tests: an in-process server on an ephemeral port and real WebSocket clients.
add_executable(drape_integration_tests test_server.cpp)
target_link_libraries(drape_integration_tests PRIVATE drape_runtime drape_ws drape_ws_client drape_test_support GTest::gtest
                                                      GTest::gtest_main)
target_compile_definitions(drape_integration_tests PRIVATE DRAPE_PROTOCOL_DIR="${PROJECT_SOURCE_DIR}/protocol"
                                                          DRAPE_BINARY="$<TARGET_FILE:drape>")
add_dependencies(drape_integration_tests drape)
drape_target_defaults(drape_integration_tests)
gtest_discover_tests(drape_integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
