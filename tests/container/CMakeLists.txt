# The container test: builds docker/Dockerfile with podman and checks the image end to end
# (needs root; takes minutes: `ctest -L container`).
add_test(NAME container COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_container.sh ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(container PROPERTIES LABELS container TIMEOUT 1200)
