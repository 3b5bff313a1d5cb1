#!/usr/bin/env bash
# Configures and builds trailsim into build/ (binary: build/bin/trailsim).
# Extra arguments go to cmake's configure step, e.g. -DTRAILSIM_CUDA=OFF.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TRAILSIM_BUILD_DIR:-build}
JOBS=${TRAILSIM_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
