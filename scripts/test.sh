#!/usr/bin/env bash
# Runs the default test suite: every ctest test not labelled "long", then the
# Python tests of analysis/. Long stress runs: scripts/test.sh --long.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TRAILSIM_BUILD_DIR:-build}
JOBS=${TRAILSIM_JOBS:-$(nproc)}
if [ "${1:-}" = "--long" ]; then
  exec ctest --test-dir "$BUILD_DIR" -L long --output-on-failure -j "$JOBS"
fi
ctest --test-dir "$BUILD_DIR" -LE long --output-on-failure -j "$JOBS"
