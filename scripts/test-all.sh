#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test:
#  1. Release build with warnings as errors, all tests (C++, the Python and Node clients and
#     examples, replay, the viewer in headless Chromium, and the container built and run with
#     podman);
#  2. AddressSanitizer + UndefinedBehaviorSanitizer build: the core, protocol and server tests,
#     and the Python tests against the sanitized server (the end-to-end rate test runs in the
#     Release build only: sanitizers slow it by design);
#  3. Debug build, the determinism (golden hash) tests.
# Exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install.sh test

echo "== release build (warnings are errors) =="
cmake --preset ci
cmake --build --preset ci
ctest --preset ci

echo "== AddressSanitizer + UBSan build =="
cmake --preset asan
cmake --build --preset asan --target drape_core_tests drape_server_tests drape_integration_tests
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --preset asan -E 'TwentyClientsKeepTheirRate' -LE 'web|browser|container'

echo "== debug build: determinism =="
cmake --preset debug
cmake --build --preset debug --target drape_core_tests
ctest --preset debug -R Determinism
