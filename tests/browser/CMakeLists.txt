# The viewer in headless Chromium against a real `drape serve` (web/'s npm ci must have run).
add_test(NAME browser_viewer COMMAND ${DRAPE_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/viewer.test.mjs)
set_tests_properties(browser_viewer PROPERTIES LABELS browser TIMEOUT 300 ENVIRONMENT "DRAPE_BINARY=$<TARGET_FILE:drape>")
