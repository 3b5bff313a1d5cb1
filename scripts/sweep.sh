#!/usr/bin/env bash
# A parameter sweep (analysis/README.md "Sweeps"): FILE is a YAML sweep file or
# the name of a ready-made one in analysis/sweeps/ (memory_latency,
# rays_in_flight, hash_placement, building_blocks, stack_entries). Arguments go
# to `python -m trailsim_analysis sweep` (--out DIR, --workers N, --scheduler
# ADDRESS, --serial, --max-points N, --scene S, --width W, --height H, --set
# KEY=VALUE; --help lists them).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH="$PWD/analysis${PYTHONPATH:+:$PYTHONPATH}" exec .venv/bin/python -m trailsim_analysis sweep "$@"
