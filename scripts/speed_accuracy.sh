#!/usr/bin/env bash
# Speed against accuracy of the unit models on traces (see analysis/README.md):
#   scripts/speed_accuracy.sh TRACE... [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH=analysis exec .venv/bin/python -m trailsim_analysis speed-accuracy "$@"
