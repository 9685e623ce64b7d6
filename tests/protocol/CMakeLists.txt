# Protocol checks run by Debian's Python (it sees the Debian python3-* packages).
find_program(DRAPE_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME protocol_schemas COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_schemas.py -v)
set_tests_properties(protocol_schemas PROPERTIES LABELS protocol)
add_test(NAME drape_run_output COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_run_output.py -v)
set_tests_properties(drape_run_output PROPERTIES LABELS protocol ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
