#!/usr/bin/env python3
"""The two-link arm of scenarios/robots/two-link-regulation.toml (barrier law on both
joints, computed torque on the exact model, from q(0) = 0, RK4, dt = 1e-3, T = 5 s)
written as a plain Python loop (math module only), timed side by side with ppsmc's
loop (crates/ppsmc-sim/examples/robot_runs.rs, one thread), with each joint's metrics
(J_u, J_peak, IAE, ISE, peak |tau|) checked against ppsmc's; and the same loop in
python-control (`control` on PyPI): a discrete-time `control.nlsys` with dt = 1e-3
whose update function is one step of the same map (the law at t_k on the state, the
torque held over the step, RK4 or Euler with the disturbance at the stage times) and
whose output is (e1, e2, tau1, tau2), simulated by `control.input_output_response` on
the grid t_k = k dt; its metrics are computed from the output arrays (NumPy, trapezoid
rule) and checked against ppsmc's too.

Arm: Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control" (2006), Ch. 7, two
uniform 1 kg, 1 m links, g = 9.81. Law per joint: s = e' + c erfinv(e/rho),
u = -c chi (e' - rho' e/rho) - G_hyb(s) s/(|s| + delta), v = q_d'' + u,
tau = clip(M v + C q' + G). Metrics by the trapezoid rule on the grid.

Why discrete time for python-control: ppsmc's loop is a sampled controller (zero-order
hold over each step); a continuous-time nlsys with the law inside the right-hand side
would be another system (continuous control), not a check of this one (not timed
here; bench/compare/compare.py times solve_ivp settings for the scalar loop). The
discrete nlsys is the same map, so the metrics agree to
rounding (the trapezoid sums are NumPy's pairwise sums instead of running sums, rho
is NumPy's exp instead of math.exp). python-control evaluates the law twice per step
(once in the update, once in the output function).

Measured (shared 2-core machine, load about 7; docs/robots.md, "Benchmarks"):

    integrator  ppsmc        plain Python            python-control 0.10.2    worst rel. diff
    rk4         400 ns/step  34657 ns/step (87x)     137387 ns/step (344x)    5.0e-15
    euler       221 ns/step  15390 ns/step (70x)     73641 ns/step (333x)     6.2e-15

Usage: python3 bench/compare/robot_compare.py [--quick] [--integrator rk4|euler]
       [--no-control]   (python-control needs `pip install -r bench/compare/requirements.txt`;
       bench/compare/run.sh makes that venv for the scalar comparison)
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

ROOT = Path(__file__).resolve().parents[2]

M1 = M2 = L1 = 1.0
LC1 = LC2 = 0.5
I1 = I2 = 1.0 / 12.0
GRAV = 9.81
RHO0, RHO_INF, LAM = 1.2, 0.02, 1.5
C = 3.0
K0 = (5.0, 14.0)
K1, GAMMA, EPS0, EPS, GLAMBDA = 4.0, 0.7, 0.3, 0.01, 2.0
DELTA = 0.002
U_MAX = (80.0, 40.0)
Q_REF = (0.8, -0.5)
D_AMP, D_OMEGA = (1.0, 0.5), (6.0, 9.0)
T_END, DT = 5.0, 1e-3

A0 = M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2) + I1 + I2
A1 = M2 * L1 * LC2
A2 = M2 * LC2 * LC2 + I2
W0, W1 = (M1 * LC1 + M2 * L1) * GRAV, M2 * LC2 * GRAV
_N = statistics.NormalDist()


def erfinv(x: float) -> float:
    """erfinv via the normal quantile, with erfc^-1 near +-1 (as ppsmc's xi_from_x)."""
    ax = abs(x)
    if ax < 0.5:
        return _N.inv_cdf((x + 1.0) / 2.0) / math.sqrt(2.0)
    m = 1.0 - ax
    mag = -_N.inv_cdf(m / 2.0) / math.sqrt(2.0)
    return mag if x > 0 else -mag


def mass(q2: float):
    c2 = math.cos(q2)
    m12 = A2 + A1 * c2
    return A0 + 2.0 * A1 * c2, m12, A2


def bias(q1: float, q2: float, w1: float, w2: float):
    h = -A1 * math.sin(q2)
    c12 = math.cos(q1 + q2)
    return (
        h * (2.0 * w1 * w2 + w2 * w2) + W0 * math.cos(q1) + W1 * c12,
        -h * w1 * w1 + W1 * c12,
    )


def accel(x, tau, d):
    q1, q2, w1, w2 = x
    m11, m12, m22 = mass(q2)
    b1, b2 = bias(q1, q2, w1, w2)
    f1, f2 = tau[0] + d[0] - b1, tau[1] + d[1] - b2
    det = m11 * m22 - m12 * m12
    return (w1, w2, (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det)


def gain(s: float, k0: float) -> float:
    r = abs(s)
    if r > EPS:
        rg = r**GAMMA
        return k0 + K1 * rg / (EPS0**GAMMA + rg)
    return GLAMBDA * math.sqrt(math.pi / 2.0) * math.exp(-r * r / 2.0)


def control(t: float, x):
    w = (RHO0 - RHO_INF) * math.exp(-LAM * t)
    rho, rho_dot = w + RHO_INF, -LAM * w
    v = []
    rows = []
    for i in range(2):
        e, de = x[i] - Q_REF[i], x[2 + i]
        xi = erfinv(e / rho)
        chi = math.sqrt(math.pi) / 2.0 * math.exp(xi * xi) / rho
        s = de + C * xi
        u = -C * chi * (de - rho_dot * e / rho) - gain(s, K0[i]) * s / (abs(s) + DELTA)
        v.append(u)
        rows.append((e, rho))
    m11, m12, m22 = mass(x[1])
    b1, b2 = bias(*x)
    tau = [m11 * v[0] + m12 * v[1] + b1, m12 * v[0] + m22 * v[1] + b2]
    tau = [max(-U_MAX[i], min(U_MAX[i], tau[i])) for i in range(2)]
    return tau, rows


def dist(t: float):
    return (D_AMP[0] * math.sin(D_OMEGA[0] * t), D_AMP[1] * math.sin(D_OMEGA[1] * t))


def step(t: float, x, tau, rk4: bool):
    """One step of the map with tau held: RK4 (disturbance at t, t + dt/2, t + dt) or Euler."""
    if rk4:
        h2 = 0.5 * DT
        dm = dist(t + h2)
        k1 = accel(x, tau, dist(t))
        k2 = accel(tuple(a + h2 * b for a, b in zip(x, k1)), tau, dm)
        k3 = accel(tuple(a + h2 * b for a, b in zip(x, k2)), tau, dm)
        k4 = accel(tuple(a + DT * b for a, b in zip(x, k3)), tau, dist(t + DT))
        return tuple(
            a + DT / 6.0 * (p + 2.0 * q + 2.0 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4)
        )
    return tuple(a + DT * b for a, b in zip(x, accel(x, tau, dist(t))))


def run(rk4: bool):
    n = round(T_END / DT)
    x = (0.0, 0.0, 0.0, 0.0)
    acc = [dict(J_u=0.0, J_peak=0.0, IAE=0.0, ISE=0.0, peak_u=0.0) for _ in range(2)]
    prev = None
    for k in range(n + 1):
        t = k * DT
        tau, rows = control(t, x)
        for i, (e, rho) in enumerate(rows):
            a = acc[i]
            a["J_peak"] = max(a["J_peak"], abs(e) / rho)
            a["peak_u"] = max(a["peak_u"], abs(tau[i]))
            if prev is not None:
                pe, pu = prev[i]
                a["J_u"] += 0.5 * DT * (pu * pu + tau[i] * tau[i])
                a["IAE"] += 0.5 * DT * (abs(pe) + abs(e))
                a["ISE"] += 0.5 * DT * (pe * pe + e * e)
        prev = [(rows[i][0], tau[i]) for i in range(2)]
        if k == n:
            break
        x = step(t, x, tau, rk4)
    return acc


def control_system(rk4: bool):
    """The loop as a discrete-time python-control system (dt = DT): state (q1, q2, q1', q2'),
    no input, outputs (e1, e2, tau1, tau2) at t_k."""
    import control as ct
    import numpy as np

    def upd(t, x, u_in, params):
        tau, _ = control(t, tuple(x))
        return np.array(step(t, tuple(x), tau, rk4))

    def out(t, x, u_in, params):
        tau, rows = control(t, tuple(x))
        return np.array([rows[0][0], rows[1][0], tau[0], tau[1]])

    return ct.nlsys(
        upd, out, inputs=0, outputs=("e1", "e2", "tau1", "tau2"), states=4, dt=DT, name="arm_loop"
    )


def run_control(rk4: bool):
    """python-control's simulation on the grid, with each joint's metrics from its outputs."""
    import control as ct
    import numpy as np

    n = round(T_END / DT)
    tgrid = np.arange(n + 1) * DT
    r = ct.input_output_response(control_system(rk4), tgrid, 0.0, X0=[0.0, 0.0, 0.0, 0.0])
    t = np.asarray(r.time)
    y = np.asarray(r.outputs)
    rho = (RHO0 - RHO_INF) * np.exp(-LAM * t) + RHO_INF

    def trap(v):
        return float(np.sum(0.5 * np.diff(t) * (v[1:] + v[:-1])))

    out = []
    for i in range(2):
        e, tau = y[i], y[2 + i]
        out.append(
            dict(
                J_u=trap(tau * tau),
                J_peak=float(np.max(np.abs(e) / rho)),
                IAE=trap(np.abs(e)),
                ISE=trap(e * e),
                peak_u=float(np.max(np.abs(tau))),
            )
        )
    return out


def timed(f, reps: int):
    times, result = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--integrator", choices=["rk4", "euler"], default="rk4")
    ap.add_argument("--no-control", action="store_true", help="skip python-control")
    args = ap.parse_args()
    rk4 = args.integrator == "rk4"
    reps_py, reps_rs, reps_ct = (1, 20, 1) if args.quick else (5, 200, 3)
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "ppsmc-sim", "--example", "robot_runs"],
        cwd=ROOT,
        check=True,
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release/examples/robot_runs"
    rust = json.loads(
        subprocess.run([exe, args.integrator, str(reps_rs)], capture_output=True, text=True, check=True).stdout
    )
    steps = round(T_END / DT)
    t_py, py = timed(lambda: run(rk4), reps_py)
    rows = [("plain Python", t_py, py, reps_py)]
    if not args.no_control:
        try:
            import control as ct
        except ImportError:
            sys.exit("python-control is not installed: pip install -r bench/compare/requirements.txt "
                     "(or pass --no-control)")
        t_ct, cm = timed(lambda: run_control(rk4), reps_ct)
        rows.append((f"python-control {ct.__version__}", t_ct, cm, reps_ct))
    worst = 0.0
    for name, _, res, _ in rows:
        for i, (p, r) in enumerate(zip(res, rust["joints"])):
            for k in ("J_u", "J_peak", "IAE", "ISE", "peak_u"):
                rel = abs(p[k] - r[k]) / max(abs(r[k]), 1e-300)
                worst = max(worst, rel)
                print(f"{name:>22} joint q{i + 1} {k:>7}: {p[k]:.10g}  ppsmc {r[k]:.10g}  rel diff {rel:.2e}")
    print(f"\n{args.integrator}, {steps} steps (measured in this one invocation, one thread):")
    print(f"  {'ppsmc':>22}: {rust['ns_per_step']:>9.0f} ns/step (median of {rust['reps']} runs)")
    for name, t, _, reps in rows:
        print(f"  {name:>22}: {t * 1e9 / steps:>9.0f} ns/step (median of {reps} runs), "
              f"{t / rust['seconds_per_run']:.0f}x ppsmc")
    tol = 1e-9
    print(f"worst relative metric difference {worst:.2e} (tolerance {tol:g})")
    return 0 if worst < tol else 1


if __name__ == "__main__":
    sys.exit(main())
