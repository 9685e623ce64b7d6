# The Python client, its examples and replay, run by Debian's Python (it sees the Debian
# python3-* packages) against the drape binary.
find_program(DRAPE_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
foreach(name client replay examples)
  add_test(NAME python_${name} COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py -v)
  set_tests_properties(python_${name} PROPERTIES LABELS python ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
endforeach()
# drape bench SUITE --quick, one ctest test per test method of test_bench.py (one per suite) so
# that `ctest -j` spreads them (4-35 s each, about 90 s in all): in the Release build only
# (label bench).
file(STRINGS test_bench.py bench_defs REGEX "^ +def test_")
file(STRINGS test_bench.py bench_methods REGEX "^    def test_[A-Za-z0-9_]+\\(self\\)")
list(TRANSFORM bench_methods REPLACE "^    def test_([A-Za-z0-9_]+).*" "\\1")
list(LENGTH bench_defs defs_count)
list(LENGTH bench_methods methods_count)
if(methods_count EQUAL 0 OR NOT methods_count EQUAL defs_count)
  message(FATAL_ERROR "test_bench.py: ${defs_count} test methods, ${methods_count} understood as Bench.test_NAME(self)")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS test_bench.py)  # a new method: reconfigure
foreach(suite ${bench_methods})
  add_test(NAME python_bench_${suite} COMMAND ${DRAPE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_bench.py -v
                                              Bench.test_${suite})
  # COST: about its seconds, so that `ctest -j` starts the long tests first even without the
  # timings of an earlier run.
  set_tests_properties(python_bench_${suite} PROPERTIES LABELS "python;bench" TIMEOUT 600 COST 20
                                                        ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
endforeach()
