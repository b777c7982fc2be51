#!/usr/bin/env bash
# The Python module's CI step, from a clean checkout: a fresh venv (python3 -m venv),
# maturin, numpy, pytest and control (python-control, whose step_info the step-response
# metrics are tested against) from PyPI, the module built as a wheel by pip through its
# PEP 517 backend (maturin, pyproject.toml) and installed, then the pytest suite, which
# compares with the `ppsmc` command (built here in debug, as the Rust tests use it).
#
#   bash crates/ppsmc-py/ci.sh           # from anywhere
#
# Environment: PPSMC_PY_VENV (default target/py-venv, recreated each time), PYTHON
# (default python3).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${PPSMC_PY_VENV:-$root/target/py-venv}"
python="${PYTHON:-python3}"
start=$(date +%s)
cd "$root"

echo "== ppsmc-py: the CLI the tests compare with"
cargo build -p ppsmc --quiet

echo "== ppsmc-py: fresh venv at $venv"
rm -rf "$venv"
"$python" -m venv "$venv"
py="$venv/bin/python"
# The maturin backend runs `maturin` from PATH.
export PATH="$venv/bin:$PATH" VIRTUAL_ENV="$venv"
"$py" -m pip install --quiet --disable-pip-version-check maturin numpy pytest control

echo "== ppsmc-py: wheel (PEP 517, maturin) and install"
# A module left by `maturin develop` would be packed into the wheel.
rm -f "$here"/python/ppsmc/_ppsmc*.so
"$py" -m pip install --disable-pip-version-check --no-build-isolation "$here"

echo "== ppsmc-py: pytest"
# Not from crates/ppsmc-py/python, so that the installed wheel is what is imported.
PPSMC_BIN="$root/target/debug/ppsmc" "$py" -m pytest -q -p no:cacheprovider "$here/tests"

echo "== ppsmc-py: done in $(( $(date +%s) - start )) s"
