#!/usr/bin/env bash
# The README's quick start. With no argument: install what is missing, build,
# and run the main job on the built-in scene. With --test: install, build and
# run every default test (C++ through ctest, Python through pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-main}
./scripts/deps.sh
./scripts/build.sh
case "$mode" in
  main) exec ./scripts/main_job.sh ;;
  --test|test) exec ./scripts/test.sh ;;
  *) echo "usage: scripts/quickstart.sh [--test]" >&2; exit 2 ;;
esac
