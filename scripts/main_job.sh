#!/usr/bin/env bash
# The main job on the built-in scene (see README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TRAILSIM_BUILD_DIR:-build}
"$BUILD_DIR/bin/trailsim" info default
"$BUILD_DIR/bin/trailsim" check default --method all --rays primary
