#!/usr/bin/env bash
# The default test suite:
#  1. every ctest test of build/ not labelled "long" (C++ unit, integration,
#     atlas), then the Python tests of analysis/;
#  2. the same C++ tests once more in build-asan/, built with clang under
#     AddressSanitizer and UndefinedBehaviorSanitizer, which also builds the
#     libFuzzer targets and runs each for a bounded time (label "fuzz").
# Options: --long runs only the long stress tests (label "long");
#          TRAILSIM_SKIP_SANITIZERS=1 skips step 2 (quick local runs).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TRAILSIM_BUILD_DIR:-build}
JOBS=${TRAILSIM_JOBS:-$(nproc)}
if [ "${1:-}" = "--long" ]; then
  exec ctest --test-dir "$BUILD_DIR" -L long --output-on-failure -j "$JOBS"
fi
echo "== C++ tests ($BUILD_DIR)"
ctest --test-dir "$BUILD_DIR" -LE 'long|fuzz' --output-on-failure -j "$JOBS"
echo "== Python tests (analysis/)"
./scripts/test_python.sh
if [ "${TRAILSIM_SKIP_SANITIZERS:-0}" = 1 ]; then
  echo "== sanitizer and fuzz run skipped (TRAILSIM_SKIP_SANITIZERS=1)"
  exit 0
fi
echo "== C++ tests under ASan+UBSan, and fuzzing (build-asan)"
CC=clang CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTRAILSIM_SANITIZE=ON \
  -DTRAILSIM_FUZZ=ON -DTRAILSIM_CUDA=OFF -DTRAILSIM_BENCH=OFF >/dev/null
cmake --build build-asan -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -LE long --output-on-failure -j "$JOBS"
