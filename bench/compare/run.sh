#!/usr/bin/env bash
# The paper's second-order closed loop in plain Python, NumPy (batch) and python-control,
# timed side by side with ppsmc in one run; checks their metrics against ppsmc's and
# prints seconds per run and the ratio to ppsmc. Needs python3 (>= 3.10) with venv/pip
# and cargo. Usage: bench/compare/run.sh [--quick]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"
if [ ! -x "$here/.venv/bin/python" ]; then
  "$py" -m venv "$here/.venv"
fi
"$here/.venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
cd "$root"
exec "$here/.venv/bin/python" "$here/compare.py" "$@"
