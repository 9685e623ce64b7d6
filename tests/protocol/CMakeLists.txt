# Protocol checks run by Debian's Python (it sees the Debian python3-* packages).
find_program(DRAPE_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME protocol_schemas COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_schemas.py -v)
set_tests_properties(protocol_schemas PROPERTIES LABELS protocol)
