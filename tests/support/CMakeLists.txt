# Test support: a client that stops reading, for the tests of slow clients.
add_library(drape_test_support STATIC stalled_client.cpp)
target_include_directories(drape_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
drape_target_defaults(drape_test_support)
