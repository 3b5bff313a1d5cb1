#!/usr/bin/env bash
# Creates the Python virtual environment of the analysis in .venv/ (at the
# repository root) and installs analysis/requirements.txt into it from PyPI.
# Idempotent: when .venv/ already holds exactly this requirements.txt (its
# SHA-256 is kept in .venv/trailsim-requirements.sha256), it returns at once.
# PYTHON picks the interpreter that creates the venv (default: python3).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
VENV="$ROOT/.venv"
REQ="$ROOT/analysis/requirements.txt"
STAMP="$VENV/trailsim-requirements.sha256"
PY=${PYTHON:-python3}

if [ ! -f "$REQ" ]; then
  echo "venv.sh: $REQ is missing" >&2
  exit 2
fi
want=$(sha256sum "$REQ" | cut -d' ' -f1)
up_to_date() { [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; }
if up_to_date; then exit 0; fi

# Two callers at once (tests and main job) must not both install: take a lock,
# then look again.
mkdir -p "$VENV"
exec 9>"$VENV/.lock"
if command -v flock >/dev/null 2>&1; then flock 9; fi
if up_to_date; then exit 0; fi

if ! command -v "$PY" >/dev/null 2>&1; then
  echo "venv.sh: $PY not found; install Python 3 (Debian: apt-get install python3 python3-venv)" >&2
  exit 2
fi
if [ ! -x "$VENV/bin/python" ]; then
  echo "venv.sh: creating $VENV" >&2
  if ! "$PY" -m venv "$VENV"; then
    echo "venv.sh: '$PY -m venv $VENV' failed; on Debian install python3-venv (apt-get install python3-venv)" >&2
    exit 2
  fi
fi
echo "venv.sh: installing $(grep -cv '^\s*\(#\|$\)' "$REQ") packages from analysis/requirements.txt (PyPI)" >&2
if ! "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"; then
  echo "venv.sh: pip install -r analysis/requirements.txt failed (see above); is PyPI reachable?" >&2
  exit 2
fi
echo "$want" >"$STAMP"
echo "venv.sh: $VENV ready" >&2
