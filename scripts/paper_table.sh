#!/usr/bin/env bash
# The paper-shaped table (README "Equal cost"): per preset, scene and ray type
# the stack's M rays/s and each other method's difference from it in percent,
# averaged over the scene's views with each view shown, into DIR/paper_table.csv
# and DIR/paper_table.html. Arguments go to `python -m trailsim_analysis
# paper-table` (--preset P, --scenes a,b, --views all|NAME,..., --camera
# LABEL=10 numbers, --width, --height, --rays, --jobs, --threads, --report-only;
# --help lists them). Run it again to go on where it stopped.
#
# Usage: scripts/paper_table.sh [--preset P] [--scenes ...] --out DIR
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH="$PWD/analysis${PYTHONPATH:+:$PYTHONPATH}" exec .venv/bin/python -m trailsim_analysis paper-table "$@"
