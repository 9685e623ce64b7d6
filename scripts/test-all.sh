#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test:
#  1. Release build with warnings as errors, all tests (C++, the Python and Node clients and
#     examples, replay, the viewer in headless Chromium); then the container test (the image
#     built and run with podman), in the background while the sanitized build compiles (it is
#     mostly downloads and a compile; no test runs beside it);
#  2. AddressSanitizer + UndefinedBehaviorSanitizer build (-O1 with assertions, portable: no
#     -march=native; -O1 compiles a fifth faster than -O2 and runs these tests as fast): the
#     core, protocol and server tests, the golden-hash determinism tests among them (so two
#     builds with different optimisation and instruction sets must give the same bits), and
#     the server's and its process's tests (the end-to-end rate test, the Python tests, the drape
#     bench checks and the heaviest contact scenes run in the Release build only: sanitizers
#     slow them by design).
# Tests run two at a time (ctest -j2), except the paced ones (Server.Paced*), which count a
# server's frames against the wall clock (20 clients keep 60 frames/s while one stalls; a
# subscriber at 10 frames/s sees every sixth of 60): they run alone after the others, in the
# Release build only, as a test beside them on a 2-core machine, or a sanitizer, takes the CPU
# their rate needs (the world then falls behind its schedule and is sent frames by wall time).
# Exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install.sh test

echo "== release build (warnings are errors) =="
cmake --preset ci
cmake --build --preset ci
# The tests that count a server's frames against the wall clock run alone, after the others.
paced='Server\.Paced'
ctest --preset ci -j2 -LE container -E "$paced"
ctest --preset ci -R "$paced" --no-tests=error

echo "== container test (in the background while the sanitized build compiles) =="
container_log="build/ci/container-test.log"
ctest --preset ci -L container > "$container_log" 2>&1 &
container_job=$!
trap 'kill "$container_job" 2> /dev/null || true' EXIT  # a failure below stops it too

echo "== AddressSanitizer + UBSan build =="
cmake --preset asan
cmake --build --preset asan --target drape_core_tests drape_server_tests drape_integration_tests

echo "== container test =="
container_status=0
wait "$container_job" || container_status=$?
cat "$container_log"
[ "$container_status" -eq 0 ] || exit "$container_status"

echo "== AddressSanitizer + UBSan tests =="
# The contact scenes that check every frame with the exact (multiprecision) intersection count,
# the run of every shipped scene (the fold, the stack and the twist among them), and the implicit
# methods' golden runs, order study, drops, 1000 stiff frames and 10 s energy run run in the
# Release build only: sanitized, each takes a minute or many. Their cheaper siblings (bad input,
# the intersection check's own cases, layers on a slope, turning edges and spinning obstacles,
# the other Implicit.* tests) run here. The Python tests run in the Release build: against a sanitized server the default cloth,
# whose hanging corners fold and are searched for self-contact every step, no longer keeps 60
# frames/s, which the client's streaming test assumes; the server's own paths run sanitized in
# the C++ server and process tests.
heavy='Determinism\.(Implicit|ErrorControlled)GoldenHashIsIndependentOfThreadsAndBands|Convergence\.ImplicitMethodsHaveTheirOrder|Collisions\.(ImplicitMethodsDropOntoASphereAndTheGround|ImplicitMethodsAtOneStepPerFrameLandOnAThinBoxNotThroughIt)|Implicit\.(StableAtOneStepPerFrameOnAVeryStiffCloth|TheMidpointRuleKeepsTheEnergyOfAnUndampedCloth)|ClothContact\.(StackedClothsStaySeparated|FoldedClothUnderAWeightNeverIntersectsItself|SameBitsOnAnyThreadCountAndAcrossRestore|DroppedPatchRestsAtTheThicknessAtAnySpeed)|ShippedScenes\.EveryOneLoadsAndRunsWithoutDiverging'
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --preset asan -j2 -E "$paced|$heavy" -LE 'web|browser|container|bench|python'

