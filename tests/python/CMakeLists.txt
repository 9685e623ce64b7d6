# The Python client, its examples and replay, run by Debian's Python (it sees the Debian
# python3-* packages) against the drape binary.
find_program(DRAPE_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
foreach(name client replay examples bench)
  add_test(NAME python_${name} COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py -v)
  set_tests_properties(python_${name} PROPERTIES LABELS python ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
endforeach()
# drape bench --quick measures for about a minute: in the Release build only (label bench).
set_tests_properties(python_bench PROPERTIES LABELS "python;bench" TIMEOUT 600)
