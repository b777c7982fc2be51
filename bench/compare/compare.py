#!/usr/bin/env python3
"""The paper's second-order closed loop written the way Python users write it today,
timed side by side with ppsmc, with its metrics checked against ppsmc's.

Scenario (docs/paper-notes.md, Fig. 2 / Table I): oscillator wn = 2, zeta = 0.15,
e(0) = [2, -0.3], PPF (rho0, rho_inf, lambda) = (2.5, 0.35, 1.4), hybrid gain
k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, Gaussian inner gain
Lambda = 0.9, c = 0.8, smoothed sign s / (|s| + 0.01), |u| <= u_max = 6.097,
d(t) = 0.25 sin(10 t), T = 10 s, dt = 1e-3 (10^4 steps), forward Euler with the
command held over each step; metrics (J_u, J_peak, J_viol, IAE, ISE, peak_u) by the
trapezoid rule on the grid. Two laws: the non-PPF baseline (s = e2 + c e1) and the
PPF-aware law as written (s = e2 + c e1 / rho(t)).

Implementations:
  C        bench/compare/c/paper_loop.c built with the system C compiler at -O3: the
           same map with ppsmc's arithmetic, one run at a time and 8 runs stepped
           together as arrays (bench/compare/run_c.sh times it against `ppsmc bench`
           for all three laws);
  python   a plain Python loop (math module), metrics accumulated online;
  numpy    N loops stepped together as NumPy arrays (all lanes start from the paper's
           e(0), so every lane does the work of one paper run); seconds per run =
           batch time / N;
  control  python-control: the closed loop as a nonlinear I/O system (control.nlsys)
           simulated by control.input_output_response, (a) in discrete time with
           dt = 1e-3 (the same Euler map, so the same numbers) and (b) in continuous
           time with the law inside the right-hand side, for several solve_ivp methods
           and tolerances; the fastest setting is the one compared;
  ppsmc    crates/ppsmc-sim/examples/bench_runs.rs (the library's simulate_into with
           online metrics, the loop that `ppsmc sweep` and `ppsmc bench` run), and
           `target/release/ppsmc bench --json` when that subcommand exists.

Usage: bench/compare/run.sh [--quick]   (installs numpy and control into .venv first)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]

WN, ZETA = 2.0, 0.15
E0 = (2.0, -0.3)
RHO0, RHO_INF, LAM = 2.5, 0.35, 1.4
K0, K1, GAMMA, EPS0, EPS, GLAMBDA = 0.8, 1.6, 0.7, 0.3, 0.01, 0.9
C, DELTA, U_MAX = 0.8, 0.01, 6.097
D_AMP, D_OMEGA = 0.25, 10.0
T_END, DT = 10.0, 1e-3
N_STEPS = round(T_END / DT)

EPS0_G = EPS0**GAMMA
G_IN = GLAMBDA * math.sqrt(math.pi / 2.0)
METRICS = ("J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u")
LAWS = ("non_ppf", "ppf_as_written")

# Tolerances of the metric check (relative, with an absolute floor for values near 0).
# The same Euler/ZOH map on the same grid: only rounding differs (ppsmc reads the sine
# disturbance by rotation and advances rho by its decay factor, both re-anchored every
# 64 steps and within 1e-13 of sin/exp; measured metric differences about 5e-15).
TOL_SAME_MAP = 1e-9
# Continuous time (the law inside the ODE, no hold, adaptive steps) against Euler with
# the command held: an O(dt) modelling difference plus the solver tolerance; J_u is the
# most sensitive (the smoothed sign's boundary layer delta = 0.01 amplifies it), and
# measured differences reach 4% for RK45 at rtol = 1e-3.
TOL_CONTINUOUS = 5e-2
ABS_FLOOR = 1e-6


# ---------------------------------------------------------------- plain Python loop
def law_py(law: str, t: float, e1: float, e2: float) -> float:
    """The command at (t, e1, e2): the same operations, in the same order, as ppsmc-core."""
    f = -2.0 * ZETA * WN * e2 - WN * WN * e1
    if law == "non_ppf":
        s = e2 + C * e1
    else:
        w = (RHO0 - RHO_INF) * math.exp(-LAM * t)
        rho, rho_dot = w + RHO_INF, -LAM * w
        psi = e1 / rho
        s = e2 + C * psi
    r = abs(s)
    if r > EPS:
        rg = r**GAMMA
        g = K0 + K1 * rg / (EPS0_G + rg)
    else:
        g = G_IN * math.exp(-r * r / 2.0)
    sgn = s / (abs(s) + DELTA)
    if law == "non_ppf":
        u = -f - C * e2 - g * sgn
    else:
        u = -f - (C / rho) * (e2 - rho_dot * psi) - g * sgn
    if abs(u) > U_MAX:
        u = math.copysign(U_MAX, u)
    return u


def run_python(law: str) -> dict:
    e1, e2 = E0
    ju = jpeak = jviol = iae = ise = peak_u = 0.0
    prev = None
    for k in range(N_STEPS + 1):
        t = k * DT
        rho = (RHO0 - RHO_INF) * math.exp(-LAM * t) + RHO_INF
        u = law_py(law, t, e1, e2)
        a = abs(e1)
        jpeak = max(jpeak, a / rho)
        peak_u = max(peak_u, abs(u))
        if prev is not None:
            pt, pe1, pu, prho = prev
            h = 0.5 * (t - pt)
            ju += h * (pu * pu + u * u)
            iae += h * (abs(pe1) + a)
            ise += h * (pe1 * pe1 + e1 * e1)
            jviol += h * (max(abs(pe1) - prho, 0.0) + max(a - rho, 0.0))
        prev = (t, e1, u, rho)
        if k == N_STEPS:
            break
        d = D_AMP * math.sin(D_OMEGA * t)
        f = -2.0 * ZETA * WN * e2 - WN * WN * e1
        e1, e2 = e1 + DT * e2, e2 + DT * (f + 1.0 * u + d)
    return dict(zip(METRICS, (ju, jpeak, jviol, iae, ise, peak_u)))


# ---------------------------------------------------------------- NumPy batch
def run_numpy(law: str, n: int) -> dict:
    e1 = np.full(n, E0[0])
    e2 = np.full(n, E0[1])
    ju = np.zeros(n)
    jpeak = np.zeros(n)
    jviol = np.zeros(n)
    iae = np.zeros(n)
    ise = np.zeros(n)
    peak_u = np.zeros(n)
    pe1 = pu = None
    prho = 0.0
    h = 0.5 * DT
    for k in range(N_STEPS + 1):
        t = k * DT
        w = (RHO0 - RHO_INF) * math.exp(-LAM * t)
        rho, rho_dot = w + RHO_INF, -LAM * w
        f = -2.0 * ZETA * WN * e2 - WN * WN * e1
        if law == "non_ppf":
            s = e2 + C * e1
        else:
            psi = e1 / rho
            s = e2 + C * psi
        r = np.abs(s)
        rg = r**GAMMA
        g = np.where(r > EPS, K0 + K1 * rg / (EPS0_G + rg), G_IN * np.exp(-r * r / 2.0))
        sgn = s / (r + DELTA)
        if law == "non_ppf":
            u = -f - C * e2 - g * sgn
        else:
            u = -f - (C / rho) * (e2 - rho_dot * psi) - g * sgn
        u = np.clip(u, -U_MAX, U_MAX)
        a = np.abs(e1)
        np.maximum(jpeak, a / rho, out=jpeak)
        np.maximum(peak_u, np.abs(u), out=peak_u)
        if pe1 is not None:
            ju += h * (pu * pu + u * u)
            iae += h * (np.abs(pe1) + a)
            ise += h * (pe1 * pe1 + e1 * e1)
            jviol += h * (np.maximum(np.abs(pe1) - prho, 0.0) + np.maximum(a - rho, 0.0))
        pe1, pu, prho = e1, u, rho
        if k == N_STEPS:
            break
        d = D_AMP * math.sin(D_OMEGA * t)
        e1, e2 = e1 + DT * e2, e2 + DT * (f + u + d)
    vals = [float(v[0]) for v in (ju, jpeak, jviol, iae, ise, peak_u)]
    spread = max(float(np.ptp(v)) for v in (ju, iae, ise))
    assert spread == 0.0, f"lanes differ by {spread}"
    return dict(zip(METRICS, vals))


# ---------------------------------------------------------------- python-control
def control_system(law: str, dt):
    import control as ct

    if dt is None:

        def upd(t, x, u_in, params):
            u = law_py(law, t, x[0], x[1])
            d = D_AMP * math.sin(D_OMEGA * t)
            f = -2.0 * ZETA * WN * x[1] - WN * WN * x[0]
            return np.array([x[1], f + u + d])

    else:

        def upd(t, x, u_in, params):
            u = law_py(law, t, x[0], x[1])
            d = D_AMP * math.sin(D_OMEGA * t)
            f = -2.0 * ZETA * WN * x[1] - WN * WN * x[0]
            return np.array([x[0] + DT * x[1], x[1] + DT * (f + u + d)])

    def out(t, x, u_in, params):
        return np.array([x[0], x[1], law_py(law, t, x[0], x[1])])

    return ct.nlsys(
        upd, out, inputs=0, outputs=("e1", "e2", "u"), states=2, dt=dt, name=f"{law}_loop"
    )


def grid_metrics(t: np.ndarray, e1: np.ndarray, u: np.ndarray) -> dict:
    rho = (RHO0 - RHO_INF) * np.exp(-LAM * t) + RHO_INF
    a = np.abs(e1)

    def trap(y):
        return float(np.sum(0.5 * np.diff(t) * (y[1:] + y[:-1])))

    return dict(
        zip(
            METRICS,
            (
                trap(u * u),
                float(np.max(a / rho)),
                trap(np.maximum(a - rho, 0.0)),
                trap(a),
                trap(e1 * e1),
                float(np.max(np.abs(u))),
            ),
        )
    )


CONTROL_SETTINGS = [
    # (label, dt, solve_ivp_method, solve_ivp_kwargs)
    ("discrete dt=1e-3 (same map)", DT, None, None),
    ("RK45 default tol", None, "RK45", {}),
    ("RK45 rtol=1e-3 atol=1e-4", None, "RK45", {"rtol": 1e-3, "atol": 1e-4}),
    ("RK23 rtol=1e-3 atol=1e-4", None, "RK23", {"rtol": 1e-3, "atol": 1e-4}),
    ("LSODA default tol", None, "LSODA", {}),
]


def run_control(law: str, setting) -> dict:
    import control as ct

    label, dt, method, kw = setting
    sys_ = control_system(law, dt)
    tgrid = np.arange(N_STEPS + 1) * DT
    if dt is None:
        r = ct.input_output_response(
            sys_, tgrid, 0.0, X0=list(E0), solve_ivp_method=method, solve_ivp_kwargs=kw
        )
    else:
        r = ct.input_output_response(sys_, tgrid, 0.0, X0=list(E0))
    y = np.asarray(r.outputs)
    return grid_metrics(np.asarray(r.time), y[0], y[2])


# ---------------------------------------------------------------- ppsmc
def sh(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)


def run_ppsmc(quick: bool) -> tuple[dict, dict | None]:
    """bench_runs (metrics and seconds per run) and, if it exists, `ppsmc bench --json`."""
    env = dict(os.environ)
    repeats = "60" if quick else "200"
    p = sh(
        ["cargo", "run", "--quiet", "--release", "-p", "ppsmc-sim", "--example", "bench_runs", "--", repeats],
        env=env,
    )
    if p.returncode != 0:
        sys.exit(f"bench_runs failed:\n{p.stderr}")
    runs = {c["name"]: c for c in json.loads(p.stdout)["cases"]}
    cli = None
    b = sh(["cargo", "build", "--quiet", "--release", "-p", "ppsmc"], env=env)
    exe = ROOT / "target" / "release" / "ppsmc"
    if b.returncode == 0 and exe.exists():
        q = sh([str(exe), "bench", "--json"])
        if q.returncode == 0:
            try:
                cli = json.loads(q.stdout)
            except json.JSONDecodeError:
                cli = None
        if cli is None:
            print(f"note: `ppsmc bench --json` not available yet ({q.stderr.strip()[:120]})")
    else:
        print("note: `cargo build --release -p ppsmc` failed; using bench_runs only")
    return runs, cli


# ---------------------------------------------------------------- hand-written C
C_SRC = Path(__file__).with_name("c") / "paper_loop.c"
# The C loop does ppsmc's arithmetic operation for operation; only the sine's exact
# anchors come from glibc's sin/cos instead of the libm crate's sincos (last-bit
# differences; measured <= 7.2e-16 relative, on the chattering index).
TOL_C = 1e-12


def run_c(law: str, mode: str, quick: bool) -> tuple[float, dict] | None:
    """bench/compare/c/paper_loop.c at -O3 (scalar, or 8 runs as arrays): seconds per
    run (its own median over 21 repeats) and its metrics; None without a C compiler."""
    exe = Path(os.environ.get("TMPDIR", "/tmp")) / "ppsmc_paper_loop"
    if not exe.exists() or exe.stat().st_mtime < C_SRC.stat().st_mtime:
        b = sh([os.environ.get("CC", "cc"), "-O3", "-ffp-contract=off", "-o", str(exe), str(C_SRC), "-lm"])
        if b.returncode != 0:
            print(f"note: no C build ({b.stderr.strip()[:120]})")
            return None
    p = sh([str(exe), mode, law, "210" if quick else "2100"])
    if p.returncode != 0:
        return None
    out = json.loads(p.stdout)
    if not out["lanes_agree"]:
        sys.exit(f"C {mode} {law}: the lanes disagree")
    return out["ns_per_step"] * N_STEPS * 1e-9, out


# ---------------------------------------------------------------- harness
def timed(fn, repeats: int, warmup: bool = False):
    times, out = [], None
    if warmup:
        fn()
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def check(ref: dict, got: dict, tol: float) -> tuple[bool, float]:
    worst = 0.0
    for m in METRICS:
        a, b = ref[m], got[m]
        err = abs(a - b) / max(abs(a), ABS_FLOOR)
        if abs(a - b) <= ABS_FLOOR * tol:
            err = 0.0
        worst = max(worst, err)
    return worst <= tol, worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and batch sizes (about a minute)")
    args = ap.parse_args()
    quick = args.quick

    import control

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, control {control.__version__}, "
          f"{os.cpu_count()} CPUs")
    print("ppsmc (release build, bench_runs) ...", flush=True)
    runs, cli = run_ppsmc(quick)

    rows = []  # (impl, law, seconds per run, metrics-ok, worst rel err, ratio basis)
    failures = []
    for law in LAWS:
        ref = runs[law]["metrics"]
        s1 = runs[law]["seconds_per_run"]
        sn = runs[law]["seconds_per_run_all_threads"]
        nthr = runs[law]["threads"]
        rows.append(("ppsmc, 1 thread", law, s1, True, 0.0))
        rows.append((f"ppsmc, {nthr} threads", law, sn, True, 0.0))

        for mode, label in (("scalar", "C loop -O3"), ("batch", "C, 8 runs as arrays (per run)")):
            got = run_c(law, mode, quick)
            if got is not None:
                ok, err = check(ref, got[1], TOL_C)
                rows.append((label, law, got[0], ok, err))

        print(f"[{law}] plain Python loop ...", flush=True)
        s, m = timed(lambda: run_python(law), 3 if quick else 5)
        ok, err = check(ref, m, TOL_SAME_MAP)
        rows.append(("Python loop", law, s, ok, err))

        for n in ((1, 1000, 10_000) if quick else (1, 100, 1000, 10_000)):
            print(f"[{law}] NumPy batch N={n} ...", flush=True)
            reps = 1 if (quick and n >= 1000) else 3
            s, m = timed(lambda: run_numpy(law, n), reps)
            ok, err = check(ref, m, TOL_SAME_MAP)
            rows.append((f"NumPy batch N={n}", law, s / n, ok, err))

        for setting in CONTROL_SETTINGS:
            label = setting[0]
            print(f"[{law}] python-control {label} ...", flush=True)
            s, m = timed(lambda: run_control(law, setting), 1 if quick else 3, warmup=True)
            tol = TOL_SAME_MAP if setting[1] is not None else TOL_CONTINUOUS
            ok, err = check(ref, m, tol)
            rows.append((f"control {label}", law, s, ok, err))

    for impl, law, s, ok, err in rows:
        if not ok:
            failures.append(f"{impl} / {law}: metrics differ from ppsmc by a relative {err:.2e}")

    # ---- table
    print()
    print("metrics of ppsmc (Euler, trapezoid on the grid):")
    for law in LAWS:
        m = runs[law]["metrics"]
        print(f"  {law:15} " + "  ".join(f"{k}={m[k]:.6f}" for k in METRICS))
    print()
    print(f"seconds per run (median), 10 s of the paper's loop, 10^4 steps; tolerance: same map "
          f"{TOL_SAME_MAP:g}, continuous time {TOL_CONTINUOUS:g} (relative)")
    hdr = f"{'implementation':34} {'law':15} {'s/run':>11} {'x ppsmc 1t':>11} {'x ppsmc all':>11}  metrics (max rel diff)"
    print(hdr)
    print("-" * len(hdr))
    for impl, law, s, ok, err in rows:
        s1 = runs[law]["seconds_per_run"]
        sn = runs[law]["seconds_per_run_all_threads"]
        print(f"{impl:34} {law:15} {s:11.3e} {s / s1:11.1f} {s / sn:11.1f}  "
              f"{'ok' if ok else 'DIFFER'} ({err:.1e})")

    # ---- targets
    print()
    print("the project's speed targets (README, Speed):")
    for law in LAWS:
        s1 = runs[law]["seconds_per_run"]
        sn = runs[law]["seconds_per_run_all_threads"]
        ns = runs[law]["ns_per_step"]
        by = {impl: s for impl, l, s, _, _ in rows if l == law}
        py = by["Python loop"]
        ctl = min(v for k, v in by.items() if k.startswith("control "))
        ctl_name = min((v, k) for k, v in by.items() if k.startswith("control "))[1]
        npb = by["NumPy batch N=10000"]
        print(f"  {law}:")
        print(f"    ns/step (Euler, f64, 1 thread)   {ns:8.1f}   target <= 30      {'met' if ns <= 30 else 'NOT met'}")
        print(f"    ms per run (1 thread)            {s1 * 1e3:8.3f}   target <= 0.3     {'met' if s1 <= 3e-4 else 'NOT met'}")
        print(f"    Python loop / ppsmc              {py / s1:8.1f}x  target >= 60x     {'met' if py / s1 >= 60 else 'NOT met'}")
        print(f"    fastest control / ppsmc          {ctl / s1:8.1f}x  target >= 500x    {'met' if ctl / s1 >= 500 else 'NOT met'}  ({ctl_name[8:]})")
        print(f"    NumPy N=10^4 / ppsmc all threads {npb / sn:8.2f}x  target > 1x       {'met' if npb / sn > 1 else 'NOT met'}")

    if cli is not None:
        print()
        print("target/release/ppsmc bench --json:")
        for c in cli.get("cases", []):
            print(f"  {c['name']:28} {c['law']:15} threads={c['threads']:<3} "
                  f"ns/step={c['ns_per_step']:9.1f} runs/s={c['runs_per_s']:10.1f}")

    out = Path(__file__).with_name("results.json")
    out.write_text(json.dumps({
        "ppsmc": runs, "ppsmc_bench": cli,
        "rows": [dict(impl=i, law=l, seconds_per_run=s, metrics_ok=ok, max_rel_diff=e)
                 for i, l, s, ok, e in rows],
    }, indent=1))
    print(f"\nwrote {out.relative_to(ROOT)}")
    if failures:
        print("\nMETRIC CHECK FAILED:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("metric check: every implementation agrees with ppsmc within its tolerance")


if __name__ == "__main__":
    main()
