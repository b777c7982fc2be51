#!/usr/bin/env bash
# Records the golden outputs that tests/golden.rs compares every build against:
#   bash crates/ppsmc/tests/golden/record.sh [PATH_TO_PPSMC]
# Run it only when an output changes on purpose, and say why in the commit.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../../.." && pwd)"
bin="${1:-$root/target/release/ppsmc}"
cd "$root"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
rm -rf "$here/reproduce" "$here/run" "$here/check" "$here/sweep" "$here/tune"
mkdir -p "$here/reproduce" "$here/run" "$here/check" "$here/sweep" "$here/tune"
"$bin" reproduce --out "$tmp/repro" >/dev/null
cp "$tmp/repro/table1.json" "$tmp/repro/table1.md" "$tmp/repro/report.md" "$here/reproduce/"
for s in scenarios/*.toml scenarios/examples/*.toml; do
  n="$(basename "$s" .toml)"
  "$bin" run "$s" --out "$tmp/run/$n" >/dev/null
  cp "$tmp/run/$n/metrics.json" "$here/run/$n.metrics.json"
  set +e
  "$bin" check "$s" --json >"$here/check/$n.json"
  echo $? >"$here/check/$n.exit"
  "$bin" check "$s" >"$here/check/$n.txt"
  set -e
done
for s in c-lambda c-line certified-monte-carlo; do
  "$bin" sweep "scenarios/sweeps/$s.toml" --out "$tmp/sweep/$s" --quiet >/dev/null
  mkdir -p "$here/sweep/$s"
  cp "$tmp/sweep/$s/runs.csv" "$tmp/sweep/$s/summary.json" "$tmp/sweep/$s/sweep.json" "$here/sweep/$s/"
done
"$bin" tune paper-second-order --budget quick --robust-runs 200 --out "$here/tune/quick.toml" >/dev/null
echo "recorded into $here"
