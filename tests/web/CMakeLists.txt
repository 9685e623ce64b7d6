# The viewer's protocol module against the fixtures, under Node (web/'s npm ci must have run).
find_program(DRAPE_NODE node REQUIRED)
add_test(NAME web_protocol COMMAND ${DRAPE_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/protocol.test.mjs)
add_test(NAME node_client COMMAND ${DRAPE_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/client.test.mjs)
set_tests_properties(node_client PROPERTIES LABELS web ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
set_tests_properties(web_protocol PROPERTIES LABELS web)
