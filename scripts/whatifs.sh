#!/usr/bin/env bash
# The five ready-made what-ifs (analysis/sweeps/: memory_latency,
# rays_in_flight, hash_placement, building_blocks, stack_entries) on one scene,
# then one report over them: OUT/whatifs.html (each chart with a reading
# generated from its numbers), each sweep's own OUT/NAME/report.html.
# Arguments go to `python -m trailsim_analysis whatifs` (--scene S, --width W,
# --height H, --workers N, --serial, --scheduler ADDRESS, --out DIR, --only
# a,b, --report-only; --help lists them). Default OUT: out/whatifs/SCENE-WxH/;
# the same command again goes on where it stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
PYTHONPATH="$PWD/analysis${PYTHONPATH:+:$PYTHONPATH}" exec .venv/bin/python -m trailsim_analysis whatifs "$@"
