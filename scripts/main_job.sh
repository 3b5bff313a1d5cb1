#!/usr/bin/env bash
# The main job on the built-in scene (see README.md): every traversal method on
# primary, shadow and diffuse rays, checked against Embree, captured, replayed
# in every unit model, charted; prints the output folder and report.html.
# Arguments go to `python -m trailsim_analysis main-job` (--width, --height,
# --out DIR, --scene, --jobs, --models, --keep-traces; --help lists them).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH="$PWD/analysis${PYTHONPATH:+:$PYTHONPATH}" exec .venv/bin/python -m trailsim_analysis main-job "$@"
