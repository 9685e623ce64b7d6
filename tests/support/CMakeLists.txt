# Test and benchmark support: a WebSocket client for driving a server.
add_library(drape_ws_test_client STATIC ws_test_client.cpp)
target_include_directories(drape_ws_test_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(drape_ws_test_client PUBLIC drape_protocol Threads::Threads
                                           PRIVATE drape::asio websocketpp::websocketpp)
drape_target_defaults(drape_ws_test_client)
