# The viewer in headless Chromium against a real `drape serve` (web/'s npm ci must have run).
add_test(NAME browser_viewer COMMAND ${DRAPE_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/viewer.test.mjs)
# COST: about its seconds, so that `ctest -j` starts it first.
set_tests_properties(browser_viewer PROPERTIES LABELS browser TIMEOUT 300 COST 55
                                               ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
