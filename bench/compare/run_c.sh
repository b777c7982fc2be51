#!/usr/bin/env bash
# The hand-written C loop of `ppsmc bench`'s map (bench/compare/c/paper_loop.c: paper
# second-order scenario, Euler, f64, online metrics; scalar, and 8 runs stepped
# together as arrays) built with the system C compiler at -O3, timed side by side with
# `ppsmc bench --json` in alternating rounds (medians), its metrics checked against
# ppsmc's (crates/ppsmc-sim/examples/paper_runs.rs: the library loop `ppsmc bench`
# times) within 1e-12 relative. Prints the table of ns per step and ppsmc's ratio to C,
# with ppsmc's 8-lane path (per run, the instruction set PPSMC_ISA names or the widest)
# against the batched C loop.
#   bash bench/compare/run_c.sh [ROUNDS=5] [PPSMC_BINARY]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
rounds="${1:-5}"
cd "$root"
tgt="${CARGO_TARGET_DIR:-$root/target}"
if [ -n "${2:-}" ]; then bin="$2"; else
  cargo build --quiet --release -p ppsmc
  bin="$tgt/release/ppsmc"
fi
cargo build --quiet --release -p ppsmc-sim --example paper_runs
runs="$tgt/release/examples/paper_runs"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
cc="${CC:-cc}"
"$cc" -O3 -ffp-contract=off -o "$tmp/paper_loop" "$here/c/paper_loop.c" -lm
laws="non_ppf ppf_as_written ppf_barrier"
for law in $laws; do "$runs" "$law" euler 1 >"$tmp/ref.$law.json"; done
for r in $(seq 1 "$rounds"); do
  "$bin" bench --json >"$tmp/ppsmc.$r.json"
  for law in $laws; do for mode in scalar batch; do
    "$tmp/paper_loop" "$mode" "$law" 2100 >"$tmp/c.$r.$mode.$law.json"
  done; done
done
python3 - "$tmp" "$rounds" "$("$cc" --version | head -1)" <<'PY'
import json, statistics, sys
tmp, rounds, ccv = sys.argv[1], int(sys.argv[2]), sys.argv[3]
laws = ["non_ppf", "ppf_as_written", "ppf_barrier"]
keys = ["J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u", "chattering",
        "saturated_fraction", "reaching_time"]
ok = True
ppsmc = {}
lanes = {}
isa = "?"
for r in range(1, rounds + 1):
    for c in json.load(open(f"{tmp}/ppsmc.{r}.json"))["cases"]:
        if c["threads"] == 1 and c["name"].endswith("/euler"):
            n = c.get("lanes", 1)
            if n == 1:
                ppsmc.setdefault(c["law"], []).append(c["ns_per_step"])
            elif n == 8:
                lanes.setdefault(c["law"], []).append(c["ns_per_step"])
                isa = c.get("isa", "?")
print(f"paper second-order scenario, Euler, f64, online metrics, 1 thread; medians of "
      f"{rounds} alternating rounds; C: {ccv}, -O3 -ffp-contract=off")
print(f"{'law':16} {'ppsmc ns':>9} {'C scalar':>9} {'C batch/run':>12} {'ppsmc/C':>8} "
      f"{'ppsmc/batch':>12} {'8 lanes ('+isa+')':>15} {'lanes/batch':>12}  metrics vs ppsmc (max rel diff)")
for law in laws:
    ref = json.load(open(f"{tmp}/ref.{law}.json"))
    med = {}
    worst = 0.0
    for mode in ["scalar", "batch"]:
        xs = []
        for r in range(1, rounds + 1):
            c = json.load(open(f"{tmp}/c.{r}.{mode}.{law}.json"))
            xs.append(c["ns_per_step"])
            if not c["lanes_agree"]:
                ok = False
                print(f"  {law} {mode}: the lanes disagree")
            for k in keys:
                d = abs(c[k] - ref[k]) / max(abs(ref[k]), 1e-300)
                worst = max(worst, d)
        med[mode] = statistics.median(xs)
    p = statistics.median(ppsmc[law])
    q = statistics.median(lanes[law]) if law in lanes else float("nan")
    if worst > 1e-12:
        ok = False
    print(f"{law:16} {p:9.1f} {med['scalar']:9.1f} {med['batch']:12.1f} "
          f"{p / med['scalar']:7.2f}x {p / med['batch']:11.2f}x {q:15.2f} {q / med['batch']:11.2f}x  {worst:.1e}")
if not ok:
    sys.exit("METRIC CHECK FAILED (C against ppsmc, 1e-12 relative)")
print("metric check: the C loops agree with ppsmc within 1e-12 relative")
PY
