#!/usr/bin/env bash
# Speed against accuracy of the unit models on traces (see analysis/README.md):
#   scripts/speed_accuracy.sh TRACE... [--out DIR] [--seeds N] [--threads 1,0]
#                             [--settings "units=32;target=1%"]
# Each sampled run is timed at every thread count given (0: all cores), in CPU
# and in wall-clock time. For timings you report, run it alone on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH=analysis exec .venv/bin/python -m trailsim_analysis speed-accuracy "$@"
