#!/usr/bin/env bash
# The hand-written C loop of `ppsmc bench`'s map (bench/compare/c/paper_loop.c: paper
# second-order scenario, Euler, f64, online metrics; scalar, and 8 runs stepped
# together as arrays) built with the system C compiler at -O3, timed side by side with
# `ppsmc bench --json` in alternating rounds (medians), its metrics checked against
# ppsmc's (crates/ppsmc-sim/examples/paper_runs.rs: the library loop `ppsmc bench`
# times) within 1e-12 relative. Prints the table of ns per step and ppsmc's ratio to C,
# with ppsmc's 8-lane path (per run, the instruction set PPSMC_ISA names or the widest)
# against the batched C loop. Then a second table from finer alternation: the library
# loop (paper_runs) and the C loop (its `fixed` mode) timed as whole processes doing the
# same runs, one after the other, ALT_ROUNDS times (default 41), min and median. Every
# program is pinned to the last CPU (taskset, where there is one): on a shared machine
# an unpinned run can be 1.5x slower than a pinned one a second later.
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
pin=()
if command -v taskset >/dev/null 2>&1; then pin=(taskset -c "$(( $(nproc) - 1 ))"); fi
cc="${CC:-cc}"
"$cc" -O3 -ffp-contract=off -o "$tmp/paper_loop" "$here/c/paper_loop.c" -lm
laws="non_ppf ppf_as_written ppf_barrier"
for law in $laws; do "$runs" "$law" euler 1 >"$tmp/ref.$law.json"; done
for r in $(seq 1 "$rounds"); do
  ${pin[@]+"${pin[@]}"} "$bin" bench --json >"$tmp/ppsmc.$r.json"
  for law in $laws; do for mode in scalar batch; do
    ${pin[@]+"${pin[@]}"} "$tmp/paper_loop" "$mode" "$law" 2100 >"$tmp/c.$r.$mode.$law.json"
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
python3 - "$runs" "$tmp/paper_loop" "${ALT_ROUNDS:-41}" ${pin[@]+"${pin[@]}"} <<'PY'
import statistics, subprocess, sys, time
runs, c_loop, rounds, pin = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
def wall(cmd):
    t0 = time.perf_counter()
    subprocess.run(pin + cmd, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0
print(f"\nthe same work timed as whole processes, alternating, {rounds} rounds "
      f"(100 runs, or 12 batches of 8), ns per run-step")
print(f"{'':7}{'law':16} {'ppsmc min':>9} {'median':>7} {'C min':>7} {'median':>7} "
      f"{'ppsmc/C (mins)':>15} {'(median ratio)':>15}")
for mode, lanes, n in [("scalar", 1, 100), ("batch", 8, 12)]:
    for law in ["non_ppf", "ppf_as_written", "ppf_barrier"]:
        steps = n * lanes * 1e4 / 1e9
        p, c = [], []
        for _ in range(rounds):
            p.append(wall([runs, law, "euler", str(n), str(lanes)]) / steps)
            c.append(wall([c_loop, mode, law, str(n), "fixed"]) / steps)
        ratio = statistics.median(a / b for a, b in zip(p, c))
        print(f"{mode:7}{law:16} {min(p):9.2f} {statistics.median(p):7.2f} {min(c):7.2f} "
              f"{statistics.median(c):7.2f} {min(p) / min(c):14.2f}x {ratio:14.2f}x")
PY
