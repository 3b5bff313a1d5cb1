#!/usr/bin/env bash
# The Python tests of analysis/ (pytest), in the project's virtual environment.
# Exits with pytest's code; "no tests collected" (pytest's 5) is a failure too.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/venv.sh
set +e
PYTHONPATH="$PWD/analysis${PYTHONPATH:+:$PYTHONPATH}" .venv/bin/python -m pytest analysis/tests -q "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then
  echo "test_python.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
